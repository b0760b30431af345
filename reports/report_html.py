"""Shared parts of the HTML/Markdown reports (reports/make_report.py, reports/sweep_report.py):
the document model rendered both as Markdown and as self-contained HTML (inline CSS, the
`data-images-ok` load script that scripts/check-report-browser reads), number formatting, and
atomic writes of text files and PNG figures.
"""
import html
import json
import math
import os
import re
import sys
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

DPI = 110
WIDTH_IN = 900 / DPI  # figures ~900 px wide
NUM_CLASS = ' class="num"'

IMAGE_CHECK_SCRIPT = """<script>
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var ok = imgs.length > 0 && imgs.every(function (i) { return i.complete && i.naturalWidth > 0; });
  document.body.setAttribute('data-images', imgs.length);
  document.body.setAttribute('data-images-ok', ok ? 'true' : 'false');
});
</script>"""

CSS = """
body { font-family: "DejaVu Sans", Helvetica, Arial, sans-serif; max-width: 960px;
       margin: 1.5em auto; padding: 0 1em; color: #222; line-height: 1.45; }
h1 { font-size: 1.6em; border-bottom: 2px solid #ccc; padding-bottom: .2em; }
h2 { font-size: 1.25em; margin-top: 1.8em; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; margin: .8em 0; font-size: .92em; }
th, td { border: 1px solid #ccc; padding: .25em .6em; text-align: left; }
th { background: #f0f0f0; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
code, pre { font-family: "DejaVu Sans Mono", monospace; font-size: .9em; background: #f5f5f5; }
pre { padding: .6em; overflow-x: auto; }
figure { margin: 1.2em 0; }
figure img { max-width: 100%; height: auto; border: 1px solid #eee; }
figcaption { font-size: .9em; color: #444; font-style: italic; }
.warning { border: 2px solid #c00; background: #fee; padding: .6em 1em; font-weight: bold; }
.note { border-left: 4px solid #999; background: #f7f7f7; padding: .3em .8em; }
"""


# ----------------------------------------------------------------------------------------------
# Number formatting

def is_num(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def pct(x):
    """Signed percentage with 2 decimals; None/NaN -> '—'."""
    return f"{100 * x:+.2f} %" if is_num(x) else "—"


def val(x, unit="", fixed=False):
    """Value with 5 significant digits (fixed: trailing zeros kept); None/NaN -> '—'."""
    if not is_num(x):
        return "—"
    return (f"{x:#.5g}" if fixed else f"{x:.5g}") + (f" {unit}" if unit else "")


# ----------------------------------------------------------------------------------------------
# Document model, rendered both as Markdown and as HTML. Inline text uses **bold** and `code`.

class Document:
    def __init__(self):
        self.blocks = []
        self.figures = 0

    def heading(self, level, text):
        self.blocks.append(("heading", level, text))

    def para(self, text):
        self.blocks.append(("para", text))

    def warning(self, text):
        self.blocks.append(("warning", text))

    def note(self, text):
        self.blocks.append(("note", text))

    def code(self, text):
        self.blocks.append(("code", text))

    def markdown_text(self, text):
        """Free Markdown: verbatim in the .md; in the HTML, one paragraph per blank-line-separated
        block (a block whose lines all start with "- " or "* " becomes a list) with **bold**,
        *italic*, `code` and [links](url)."""
        self.blocks.append(("markdown", text))

    def table(self, header, rows, numeric_from=1):
        """numeric_from: index of the first right-aligned column."""
        self.blocks.append(("table", header, rows, numeric_from))

    def figure(self, file, alt, caption):
        self.figures += 1
        self.blocks.append(("figure", file, alt, f"Figure {self.figures}: {caption}"))

    # -- Markdown
    def markdown(self):
        out = []
        for b in self.blocks:
            kind = b[0]
            if kind == "heading":
                out += ["#" * b[1] + " " + b[2], ""]
            elif kind == "para":
                out += [b[1], ""]
            elif kind == "warning":
                out += [f"> **⚠ {b[1]}**", ""]
            elif kind == "note":
                out += [f"> {b[1]}", ""]
            elif kind == "code":
                out += ["```", b[1], "```", ""]
            elif kind == "markdown":
                out += [b[1].strip("\n"), ""]
            elif kind == "table":
                header, rows = b[1], b[2]
                cell = lambda c: str(c).replace("|", "\\|")  # noqa: E731
                out.append("| " + " | ".join(cell(c) for c in header) + " |")
                out.append("|" + "---|" * len(header))
                out += ["| " + " | ".join(cell(c) for c in r) + " |" for r in rows]
                out.append("")
            elif kind == "figure":
                out += [f"![{b[2]}]({b[1]})", "", f"*{b[3]}*", ""]
        return "\n".join(out).rstrip() + "\n"

    # -- HTML
    @staticmethod
    def inline(text):
        t = html.escape(text, quote=False)
        t = re.sub(r"`([^`]+)`", r"<code>\1</code>", t)
        return re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", t)

    @classmethod
    def inline_markdown(cls, text):
        """inline() plus *italic* and [text](url) (http(s), relative or # links only)."""
        t = cls.inline(text)
        t = re.sub(r"(?<![*\w])\*([^*\s][^*]*?)\*(?![*\w])", r"<em>\1</em>", t)

        def link(m):
            url = html.unescape(m.group(2))
            if re.match(r"^[a-zA-Z][a-zA-Z0-9+.-]*:", url) and not re.match(r"^https?:", url):
                return m.group(0)  # no javascript: and the like
            return f'<a href="{html.escape(url)}">{m.group(1)}</a>'
        return re.sub(r"\[([^\]]+)\]\(([^)\s]+)\)", link, t)

    @classmethod
    def markdown_html(cls, text):
        out = []
        for block in re.split(r"\n\s*\n", text.strip()):
            lines = [ln.strip() for ln in block.splitlines() if ln.strip()]
            if not lines:
                continue
            if all(re.match(r"^[-*] ", ln) for ln in lines):
                out.append("<ul>" + "".join(f"<li>{cls.inline_markdown(ln[2:])}</li>"
                                            for ln in lines) + "</ul>")
            else:
                heading = re.match(r"^(#{1,6}) (.*)$", lines[0]) if len(lines) == 1 else None
                if heading:
                    n = min(len(heading.group(1)) + 2, 6)  # below the report's own h1/h2
                    out.append(f"<h{n}>{cls.inline_markdown(heading.group(2))}</h{n}>")
                else:
                    out.append(f"<p>{cls.inline_markdown(' '.join(lines))}</p>")
        return out

    def html(self, title):
        h = ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
             f"<title>{html.escape(title)}</title>", f"<style>{CSS}</style>",
             IMAGE_CHECK_SCRIPT, "</head>", "<body>"]
        for b in self.blocks:
            kind = b[0]
            if kind == "heading":
                h.append(f"<h{b[1]}>{self.inline(b[2])}</h{b[1]}>")
            elif kind == "para":
                h.append(f"<p>{self.inline(b[1])}</p>")
            elif kind == "warning":
                h.append(f'<div class="warning">⚠ {self.inline(b[1])}</div>')
            elif kind == "note":
                h.append(f'<p class="note">{self.inline(b[1])}</p>')
            elif kind == "code":
                h.append(f"<pre><code>{html.escape(b[1])}</code></pre>")
            elif kind == "markdown":
                h += self.markdown_html(b[1])
            elif kind == "table":
                header, rows, nf = b[1], b[2], b[3]
                h.append("<table>")
                h.append("<tr>" + "".join(f"<th>{self.inline(str(c))}</th>" for c in header)
                         + "</tr>")
                for r in rows:
                    cells = [f"<td{NUM_CLASS if i >= nf else ''}>{self.inline(str(c))}</td>"
                             for i, c in enumerate(r)]
                    h.append("<tr>" + "".join(cells) + "</tr>")
                h.append("</table>")
            elif kind == "figure":
                h.append(f'<figure><img src="{html.escape(b[1])}" alt="{html.escape(b[2])}">'
                         f"<figcaption>{self.inline(b[3])}</figcaption></figure>")
        h += ["</body>", "</html>"]
        return "\n".join(h) + "\n"


# ----------------------------------------------------------------------------------------------
# Atomic writes

def write_atomic(path, text):
    d = os.path.dirname(path) or "."
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=os.path.splitext(path)[1], dir=d)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def save_png(fig, directory, name):
    """Saves the figure atomically into directory/name (temp name + os.replace) and closes it."""
    path = os.path.join(directory, name)
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".png", dir=directory)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=DPI, format="png")
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        if os.path.exists(tmp):
            os.remove(tmp)
    return name


# ----------------------------------------------------------------------------------------------
# The reports' shared frame: input, output, errors

class ReportError(Exception):
    """A problem with the run or sweep directory that stops the report (exit 1)."""


def read_json_in(directory, name, what):
    """directory/name as JSON; ReportError naming the file when either is missing or unreadable.
    Returns (path, data)."""
    if not os.path.isdir(directory):
        raise ReportError(f"{what} directory {directory} does not exist")
    path = os.path.join(directory, name)
    if not os.path.isfile(path):
        raise ReportError(f"{path} is missing")
    try:
        with open(path, encoding="utf-8") as f:
            return path, json.load(f)
    except (OSError, ValueError) as e:
        raise ReportError(f"{path} is unreadable: {e}") from None


def write_report(doc, directory, stem, title):
    """directory/stem.md and directory/stem.html, atomically; prints what it wrote."""
    md, htm = os.path.join(directory, stem + ".md"), os.path.join(directory, stem + ".html")
    try:
        write_atomic(md, doc.markdown())
        write_atomic(htm, doc.html(title))
    except OSError as e:
        raise ReportError(f"cannot write the report in {directory}: {e}") from None
    print(f"wrote {htm} and {md} ({doc.figures} figures)")


def run_report(main, program):
    """Runs main(sys.argv); a ReportError is one line `PROGRAM: error: ...` and exit 1."""
    try:
        main(sys.argv)
    except ReportError as e:
        print(f"{program}: error: {e}", file=sys.stderr)
        sys.exit(1)
