#!/usr/bin/python3
"""Writes the report of one sweep directory (`demfem sweep SWEEP.json --out DIR`, docs/sweep.md),
as DIR/sweep.md and DIR/sweep.html (same content), with its PNG figures beside them in DIR.

Usage: /usr/bin/python3 reports/sweep_report.py SWEEP_DIR

Reads SWEEP_DIR/sweep.json (required: name, source, varied, report, rows) and, where present,
each case's cases/NNN/summary.json (the commit) and cases/NNN.json (the case scene: the value of a
key that the case's row lacks). Sections, each only where the data supports it:
  1. the sweep: file, cases and their outcome, varied keys, total time, commit(s); then
     `report.notes`;
  2. speed against accuracy (DEM rows with errors): case wall time against |E error| and |ν
     error|, coloured by `report.group`, the Pareto front (not dominated in time and error) drawn
     and listed, unstable and failed cases drawn as red crosses on the top edge and listed;
  3. FEM DoFs against error (rows with fem.dofs and no DEM errors, or `report.fem_reference`):
     |E_macro − reference| / reference and wall time against DoFs, per group, observed orders;
  4. stability map (`report.map`): one line per combination of the map's row keys along its x
     key, the measured boundary of each line, the static solver's feedback gain against x with
     `report.theory` curves, and the E and ν errors of the stable cases against x;
  5. every case: varied values, outcome, errors, steps or iterations, seconds.
The `report` object of the sweep file (every key optional):
  group          str or [str]  the key(s) whose values colour the points; default: the first
                               varied key with non-numeric values that differ between cases (FEM
                               section: the varied keys the FEM sees, other than the mesh size)
  nu_measure     str           nu_faces (default) | nu_bonds | nu_diagonal | nu_interior
  pareto         bool          true (default): the speed-against-accuracy section
  fem_reference  number|bool|"finest"  the exact E_macro (Pa), or true/"finest": each group's
                               finest case; setting it draws the FEM section
  map            {"x": str, "rows": [str]}  the stability map (rows default [])
  theory         [{"label": str, "expression": str}]  curves on the feedback-gain panel; the
                               expression is numpy in x (only the names x and np)
  notes          str           Markdown, after the header
An unknown or malformed report key is an error. Figures: speed_accuracy.png, fem_convergence.png,
stability_map.png, stability_gain.png, stability_errors.png (cases.png when none of them can be
drawn). sweep.md and sweep.html are written atomically.
Exit status 1 with one line `sweep_report: error: ...` if SWEEP_DIR, sweep.json or a report key
is unusable.
"""
import ast
import json
import math
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import FixedLocator, FuncFormatter, NullFormatter  # noqa: E402
from report_html import (WIDTH_IN, Document, ReportError, is_num, pct, read_json_in,  # noqa: E402
                         run_report, save_png, val, write_report)

FIGURE_FILES = ("speed_accuracy.png", "fem_convergence.png", "stability_map.png",
                "stability_gain.png", "stability_errors.png", "cases.png")
NU_MEASURES = {"nu_faces": "ν side faces", "nu_bonds": "ν bond average (Eq. 26)",
               "nu_diagonal": "ν longest diagonal (Eq. 26)", "nu_interior": "ν interior fit"}
NU_SHORT = {"nu_faces": "ν faces", "nu_bonds": "ν bonds", "nu_diagonal": "ν diagonal",
            "nu_interior": "ν interior"}
REPORT_KEYS = ("group", "nu_measure", "pareto", "fem_reference", "map", "theory", "notes")
# Varied keys that set the FEM mesh size: not groups of the DoF convergence plot by default.
MESH_KEYS = ("fem.initial_refinement", "fem.coarse_cells", "fem.max_cycles", "fem.max_dofs",
             "fem.tolerance", "fem.refine_fraction")
COLOURS = plt.rcParams["axes.prop_cycle"].by_key()["color"]
MARKERS = "osD^vP*h<>p"
STATUS_STYLE = {  # status: (marker, colour, legend label)
    "ok": ("o", "#2a9d3a", "stable (converged)"),
    "unstable": ("x", "#d62728", "unstable (number: blow-up step)"),
    "not converged": ("s", "#ff8c00", "finished, not converged"),
    "failed": ("X", "#333333", "failed (solver error)"),
}
LABEL_ALL_POINTS = 30  # label every point up to this many; beyond it only the Pareto front
MAX_VARIED_COLUMNS = 6  # more varied keys than this: one "values" column in the case table
# numpy names an expression may use besides its ufuncs (np.sqrt, np.abs, np.minimum, ...)
NP_EXTRA = {"pi", "e", "inf", "where", "clip", "full_like", "ones_like", "zeros_like"}


# ----------------------------------------------------------------------------------------------
# Values

def text(v):
    """A varied value for a label or table cell."""
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return val(v)
    if isinstance(v, (list, dict)):
        return json.dumps(v, separators=(",", ":"))
    return str(v)


def seconds(s):
    if not is_num(s):
        return "—"
    if s < 120:
        return f"{s:.3g} s"
    if s < 7200:
        return f"{int(s // 60)} min {s % 60:.0f} s"
    return f"{int(s // 3600)} h {int(s % 3600 // 60)} min"


def sortable(v):
    """Sort key that orders numbers numerically and everything else as text, numbers first."""
    return (0, v, "") if is_num(v) else (1, 0, text(v))


def distinct(values):
    """values in order of first appearance, once each (lists and dicts too; 1 and true differ)."""
    out, seen = [], set()
    for v in values:
        k = json.dumps(v, sort_keys=True, default=str)
        if k not in seen:
            seen.add(k)
            out.append(v)
    return out


def log_floor(values):
    """A positive floor for log axes: a decade below the smallest positive value."""
    pos = [v for v in values if is_num(v) and v > 0]
    return min(pos) / 10 if pos else 1e-12


# ----------------------------------------------------------------------------------------------
# Sweep data

class Sweep:
    """sweep.json and what the report reads from the case directories."""

    def __init__(self, path):
        self.path = path
        spath, d = read_json_in(path, "sweep.json", "sweep")
        if not isinstance(d, dict):
            raise ReportError(f"{spath} is not a JSON object")
        rows = d.get("rows")
        if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
            raise ReportError(f"{spath}: `rows` must be a list of objects")
        if not rows:
            raise ReportError(f"{spath} has no rows (no case ran)")
        varied = d.get("varied", [])
        if not isinstance(varied, list) or not all(isinstance(k, str) for k in varied):
            raise ReportError(f"{spath}: `varied` must be a list of keys, got {varied!r}")
        report = d.get("report") or {}
        if not isinstance(report, dict):
            raise ReportError(f"report: must be an object, got {json.dumps(report)}")
        self.rows = rows
        for k, r in enumerate(rows):
            r.setdefault("case", f"{k:03d}")
        self.name = str(d.get("name") or os.path.basename(os.path.normpath(path)))
        self.description = d.get("description") or ""
        self.source = str(d.get("source") or "?")
        self.varied = varied
        self.report = report
        self._scenes = {}
        commits = []
        for r in rows:
            s = self._json(os.path.join(path, "cases", str(r["case"]), "summary.json"))
            c = s.get("demfem", {}).get("commit") if isinstance(s.get("demfem"), dict) else None
            if c:
                commits.append(str(c))
        self.commits = distinct(commits)
        commit = ", ".join(self.commits) if self.commits else "unknown"
        self.caption_tail = f"Sweep `{self.source}`, commit {commit}."

    @staticmethod
    def _json(p):
        try:
            with open(p, encoding="utf-8") as f:
                d = json.load(f)
            return d if isinstance(d, dict) else {}
        except (OSError, ValueError):
            return {}

    def scene(self, case):
        if case not in self._scenes:
            self._scenes[case] = self._json(os.path.join(self.path, "cases", f"{case}.json"))
        return self._scenes[case]

    def value(self, row, key):
        """The row's value of a dotted key, else the case scene's (the base value), else None."""
        if key in row:
            return row[key]
        d = self.scene(row["case"])
        for part in key.split("."):
            if not isinstance(d, dict) or part not in d:
                return None
            d = d[part]
        return d if not isinstance(d, dict) else None

    def has_key(self, key):
        return any(self.value(r, key) is not None for r in self.rows)

    def combo(self, row, keys):
        return tuple(self.value(row, k) for k in keys)


def dem_ran(row):
    return any(k in row for k in ("dem.stable", "dem.solver", "dem.steps", "dem.E_error"))


def status(row):
    """failed | unstable | not converged | ok | no DEM."""
    if row.get("error") not in (None, ""):
        return "failed"
    if not dem_ran(row):
        return "no DEM"
    if row.get("dem.stable") is False:
        return "unstable"
    if row.get("dem.converged") is False:
        return "not converged"
    return "ok"


def status_cell(row):
    s = status(row)
    if s == "failed":
        msg = str(row.get("error"))
        return "**failed**: " + (msg if len(msg) <= 80 else msg[:77] + "…")
    if s == "unstable":
        step = row.get("dem.unstable_step")
        return "**unstable**" + (f" (step {step})" if step is not None else "")
    return {"ok": "stable", "not converged": "not converged", "no DEM": "—"}[s]


def steps_cell(row):
    if row.get("dem.solver") == "static":
        it = row.get("dem.static_iterations")
        return f"{it} it." if it is not None else "—"
    return text(row.get("dem.steps")) if row.get("dem.steps") is not None else "—"


# ----------------------------------------------------------------------------------------------
# Report keys

class Options:
    def __init__(self, sweep):
        r = sweep.report
        for k in r:
            if k not in REPORT_KEYS:
                raise ReportError(f"report.{k}: unknown report key (known: "
                                  + ", ".join(REPORT_KEYS) + ")")
        self.group = self._keys(sweep, "group", r.get("group"), allow_empty=False) \
            if r.get("group") is not None else None
        self.nu_measure = r.get("nu_measure", "nu_faces")
        if self.nu_measure not in NU_MEASURES:
            raise ReportError(f"report.nu_measure: {json.dumps(self.nu_measure)} is not one of "
                              + ", ".join(NU_MEASURES))
        self.pareto = r.get("pareto", True)
        if not isinstance(self.pareto, bool):
            raise ReportError(f"report.pareto: must be true or false, got "
                              f"{json.dumps(self.pareto)}")
        fr = r.get("fem_reference")
        if fr is None or fr is False:
            self.fem_reference = None
        elif fr is True or fr == "finest":
            self.fem_reference = "finest"
        elif is_num(fr) and fr > 0:
            self.fem_reference = float(fr)
        else:
            raise ReportError(f"report.fem_reference: must be a positive number (the exact "
                              f"E_macro, Pa), true or \"finest\", got {json.dumps(fr)}")
        self.map = self._map(sweep, r.get("map"))
        self.theory = self._theory(r.get("theory"))
        self.notes = r.get("notes")
        if self.notes is not None and not isinstance(self.notes, str):
            raise ReportError(f"report.notes: must be a string (Markdown), got "
                              f"{json.dumps(self.notes)[:80]}")

    @staticmethod
    def _keys(sweep, name, v, allow_empty):
        keys = [v] if isinstance(v, str) else v
        if not isinstance(keys, list) or not all(isinstance(k, str) and k for k in keys) \
                or (not keys and not allow_empty):
            raise ReportError(f"report.{name}: must be a dotted key or a list of them, got "
                              f"{json.dumps(v)}")
        for k in keys:
            if not sweep.has_key(k):
                raise ReportError(f"report.{name}: no case has the key {json.dumps(k)}")
        return keys

    def _map(self, sweep, m):
        if m is None:
            return None
        if not isinstance(m, dict):
            raise ReportError(f"report.map: must be an object {{\"x\": key, \"rows\": [keys]}}, "
                              f"got {json.dumps(m)}")
        for k in m:
            if k not in ("x", "rows"):
                raise ReportError(f"report.map.{k}: unknown key (known: x, rows)")
        x = m.get("x")
        if not isinstance(x, str) or not x:
            raise ReportError(f"report.map.x: must be a dotted key, got {json.dumps(x)}")
        if not sweep.has_key(x):
            raise ReportError(f"report.map.x: no case has the key {json.dumps(x)}")
        rows = self._keys(sweep, "map.rows", m.get("rows", []), allow_empty=True)
        return {"x": x, "rows": rows}

    @staticmethod
    def _theory(t):
        if t is None:
            return []
        if not isinstance(t, list):
            raise ReportError(f"report.theory: must be a list of {{\"label\", \"expression\"}} "
                              f"objects, got {json.dumps(t)}")
        out = []
        for k, item in enumerate(t):
            where = f"report.theory[{k}]"
            if not isinstance(item, dict) or set(item) - {"label", "expression"}:
                raise ReportError(f"{where}: must be an object with `label` and `expression` "
                                  f"only, got {json.dumps(item)}")
            label, expr = item.get("label"), item.get("expression")
            if not isinstance(label, str) or not label:
                raise ReportError(f"{where}.label: must be a non-empty string, got "
                                  f"{json.dumps(label)}")
            if not isinstance(expr, str) or not expr.strip():
                raise ReportError(f"{where}.expression: must be a string, got {json.dumps(expr)}")
            code = compile_expression(expr, f"{where}.expression")
            evaluate(code, np.linspace(0.1, 0.4, 4), expr, f"{where}.expression")
            out.append((label, expr, code))
        return out


def compile_expression(expr, where):
    """Compiles a numpy expression in x; only the names x and np (np.<ufunc> and NP_EXTRA),
    numbers, arithmetic, comparisons and calls of np functions are allowed."""
    try:
        tree = ast.parse(expr.strip(), mode="eval")
    except SyntaxError as e:
        raise ReportError(f"{where}: {json.dumps(expr)} is not an expression ({e.msg})") from None
    allowed = (ast.Expression, ast.BinOp, ast.UnaryOp, ast.Compare, ast.Call, ast.Attribute,
               ast.Name, ast.Constant, ast.Load, ast.operator, ast.unaryop, ast.cmpop)
    np_attrs = set()
    for node in ast.walk(tree):
        if not isinstance(node, allowed):
            raise ReportError(f"{where}: {json.dumps(expr)}: {type(node).__name__} is not "
                              f"allowed (only arithmetic on x, numbers and np functions)")
        if isinstance(node, ast.Constant) and (not isinstance(node.value, (int, float))
                                               or isinstance(node.value, bool)):
            raise ReportError(f"{where}: {json.dumps(expr)}: only numbers may be constants, got "
                              f"{node.value!r}")
        if isinstance(node, ast.Name) and node.id not in ("x", "np"):
            raise ReportError(f"{where}: {json.dumps(expr)}: the name {node.id!r} is not allowed "
                              f"(only x and np)")
        if isinstance(node, ast.Attribute):
            if not isinstance(node.value, ast.Name) or node.value.id != "np":
                raise ReportError(f"{where}: {json.dumps(expr)}: only np.<function> attributes "
                                  f"are allowed")
            a = node.attr
            if a.startswith("_") or not (isinstance(getattr(np, a, None), np.ufunc)
                                         or a in NP_EXTRA):
                raise ReportError(f"{where}: {json.dumps(expr)}: np.{a} is not allowed (numpy "
                                  f"ufuncs and " + ", ".join(sorted(NP_EXTRA)) + ")")
            np_attrs.add(id(node.value))
        if isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Attribute) or node.keywords:
                raise ReportError(f"{where}: {json.dumps(expr)}: only np functions may be called, "
                                  f"with positional arguments")
    for node in ast.walk(tree):  # np alone (not np.<name>) is not a value
        if isinstance(node, ast.Name) and node.id == "np" and id(node) not in np_attrs:
            raise ReportError(f"{where}: {json.dumps(expr)}: np must be followed by .<function>")
    tree = ast.fix_missing_locations(_FloatConstants().visit(tree))
    return compile(tree, "<theory>", "eval")


class _FloatConstants(ast.NodeTransformer):
    """Integer constants become floats, so that a power overflows at once instead of building
    a huge integer (9**9**9)."""

    def visit_Constant(self, node):
        return ast.copy_location(ast.Constant(float(node.value)), node)


def evaluate(code, x, expr, where):
    try:
        with np.errstate(all="ignore"):
            y = eval(code, {"__builtins__": {}}, {"x": x, "np": np})  # noqa: S307 (checked AST)
        y = np.broadcast_to(np.asarray(y, dtype=float), x.shape)
    except Exception as e:  # a numpy error of the user's expression
        raise ReportError(f"{where}: {json.dumps(expr)} cannot be evaluated on x: "
                          f"{type(e).__name__}: {e}") from None
    return y


# ----------------------------------------------------------------------------------------------
# Sections

def section_header(doc, sw):
    doc.heading(1, f"Sweep: {sw.name}")
    if sw.description:
        doc.para(sw.description)
    counts = {}
    for r in sw.rows:
        counts[status(r)] = counts.get(status(r), 0) + 1
    failed = [r for r in sw.rows if status(r) == "failed"]
    if failed:
        doc.warning(f"{len(failed)} case(s) failed: "
                    + "; ".join(f"{r['case']} ({r['error']})" for r in failed[:5])
                    + (" …" if len(failed) > 5 else ""))
    if len(sw.commits) > 1:
        doc.warning(f"The cases ran at {len(sw.commits)} different commits: "
                    + ", ".join(sw.commits) + ".")
    names = {"ok": "stable", "unstable": "unstable", "not converged": "not converged",
             "failed": "failed", "no DEM": "without DEM"}
    outcome = ", ".join(f"{n} {names[s]}" for s, n in counts.items())
    varied = []
    for k in sw.varied:
        raw = distinct(sw.value(r, k) for r in sw.rows)
        if all(is_num(v) for v in raw):
            raw = sorted(raw)
        vs = distinct(text(v) for v in raw)
        shown = ", ".join(vs[:8]) + (", …" if len(vs) > 8 else "")
        varied.append(f"`{k}` ({len(vs)}: {shown})")
    secs = [r.get("case_seconds") for r in sw.rows if is_num(r.get("case_seconds"))]
    slow = max((r for r in sw.rows if is_num(r.get("case_seconds"))),
               key=lambda r: r["case_seconds"], default=None)
    rows = [("sweep file", f"`{sw.source}`"),
            ("output", f"`{os.path.normpath(sw.path)}`"),
            ("cases", f"{len(sw.rows)} ({outcome})"),
            ("varied keys", "; ".join(varied) if varied else "none (the base scene only)"),
            ("total time", seconds(sum(secs)) + (
                f" (median case {seconds(float(np.median(secs)))}, slowest case "
                f"{slow['case']}: {seconds(slow['case_seconds'])})" if secs else "")),
            ("commit", ", ".join(sw.commits) if sw.commits else
             "unknown (no case summary.json)")]
    solvers = distinct(r.get("dem.solver") for r in sw.rows if r.get("dem.solver"))
    if solvers:
        rows.append(("DEM solver", ", ".join(
            f"{s} ({sum(r.get('dem.solver') == s for r in sw.rows)})" for s in solvers)))
    shown = {k: v for k, v in sw.report.items() if k != "notes"}
    if shown:
        rows.append(("report keys", f"`{json.dumps(shown, ensure_ascii=False)}`"))
    doc.table(("sweep", ""), rows, numeric_from=99)


def short_value(key, v):
    """A value in a label: a string alone (it says what it is), anything else as
    last-part-of-key=value (poisson_term=true, nu=0.3)."""
    return v if isinstance(v, str) else f"{key.rsplit('.', 1)[-1]}={text(v)}"


def group_label(keys, values):
    if not keys:
        return "all cases"
    if len(keys) == 1:
        return text(values[0])
    return ", ".join(short_value(k, v) for k, v in zip(keys, values))


def varying_keys(sw, keys, rows=None):
    """The keys with more than one value over the rows."""
    rows = sw.rows if rows is None else rows
    return [k for k in keys if len(distinct(sw.value(r, k) for r in rows)) > 1]


def log_ticks(axis, limits):
    """Readable ticks on a log axis spanning less than two decades (the default labels minor
    ticks there, and they overlap): the sparsest of 1-2-5, 1-2-3-5, 1-1.5-2-3-5-7 (× powers of
    ten) with at least 3 ticks inside the limits, labelled with 3 significant digits."""
    lo, hi = sorted(limits)
    if not (lo > 0 and hi > lo) or hi / lo >= 100:
        return
    for subs in ((1, 2, 5), (1, 2, 3, 5), (1, 1.5, 2, 3, 5, 7)):
        ticks = [m * 10.0 ** e for e in range(math.floor(math.log10(lo)) - 1,
                                              math.ceil(math.log10(hi)) + 1) for m in subs]
        ticks = [t for t in ticks if lo <= t * (1 + 1e-9) and t <= hi * (1 + 1e-9)]
        if len(ticks) >= 3:
            break
    axis.set_major_locator(FixedLocator(ticks))
    axis.set_major_formatter(FuncFormatter(
        lambda x, _: f"{x:.0f}" if 1 <= x < 1e6 and x == round(x) else f"{x:.3g}"))
    axis.set_minor_formatter(NullFormatter())


def label_points(ax, items, fontsize=6.5):
    """Annotates (xy, label) items in order, leaving out a label that would overlap one already
    placed (boxes estimated in pixels); the figure must have been drawn with its final limits."""
    placed = []
    cw, ch = 0.62 * fontsize * ax.figure.dpi / 72, 1.2 * fontsize * ax.figure.dpi / 72
    for xy, lab in items:
        if not lab:
            continue
        lab = lab if len(lab) <= 28 else lab[:27] + "…"
        px, py = ax.transData.transform(xy)
        box = (px + 4, py + 3, px + 4 + cw * len(lab), py + 3 + ch)
        if any(box[0] < b[2] and b[0] < box[2] and box[1] < b[3] and b[1] < box[3]
               for b in placed):
            continue
        placed.append(box)
        ax.annotate(lab, xy, xytext=(4, 3), textcoords="offset points", fontsize=fontsize,
                    color="#444")


def pareto_front(points):
    """points: [(time, error, payload)] -> the non-dominated ones, sorted by time."""
    front, best = [], math.inf
    for t, e, p in sorted(points, key=lambda q: (q[0], q[1])):
        if e < best:
            front.append((t, e, p))
            best = e
    return front


def section_speed(doc, sw, opts):
    measured = [r for r in sw.rows if dem_ran(r) and is_num(r.get("dem.E_error"))]
    if not measured or not opts.pareto:
        return None
    nu_key = f"dem.{opts.nu_measure}_error"
    nu_label = NU_MEASURES[opts.nu_measure]
    if opts.group is not None:
        gkeys = opts.group
    else:
        gkeys = next(([k] for k in varying_keys(sw, sw.varied)
                      if any(not is_num(sw.value(r, k)) and sw.value(r, k) is not None
                             for r in sw.rows)), [])
    lkeys = [k for k in varying_keys(sw, sw.varied) if k not in gkeys][:2]
    groups = distinct(sw.combo(r, gkeys) for r in sw.rows)
    doc.heading(2, "Speed against accuracy")

    fig, axd = plt.subplot_mosaic([["E", "nu"], ["legend", "legend"]], layout="constrained",
                                  figsize=(WIDTH_IN, 0.52 * WIDTH_IN),
                                  gridspec_kw={"height_ratios": [1, 0.14]})
    axes = [axd["E"], axd["nu"]]
    fronts, bad_drawn, floors, labels_of = {}, [], [], {}
    for ax, key, name in ((axes[0], "dem.E_error", "E"), (axes[1], nu_key, nu_label)):
        pts = [(r["case_seconds"], abs(r[key]), r) for r in sw.rows
               if status(r) == "ok" and is_num(r.get("case_seconds")) and is_num(r.get(key))]
        floor = log_floor([p[1] for p in pts])
        if any(p[1] == 0 for p in pts):
            floors.append(name)
        for gi, g in enumerate(groups):
            gp = [(t, max(e, floor)) for t, e, r in pts if sw.combo(r, gkeys) == g]
            if gp:
                ax.plot(*zip(*gp), ls="none", marker=MARKERS[gi % len(MARKERS)],
                        color=COLOURS[gi % len(COLOURS)], ms=6, alpha=0.85,
                        label=group_label(gkeys, g))
        nc = [(r["case_seconds"], max(abs(r[key]), floor)) for r in sw.rows
              if status(r) == "not converged" and is_num(r.get("case_seconds"))
              and is_num(r.get(key))]
        if nc:
            ax.plot(*zip(*nc), ls="none", marker="s", mfc="none", mec="#ff8c00", ms=8, mew=1.5,
                    label="not converged")
        front = pareto_front(pts)
        fronts[name] = front
        if front:
            ax.plot([t for t, _, _ in front], [max(e, floor) for _, e, _ in front], "-",
                    color="k", lw=1, drawstyle="steps-post", zorder=1, label="Pareto front")
            ax.plot([t for t, _, _ in front], [max(e, floor) for _, e, _ in front], "o",
                    mfc="none", mec="k", ms=10, mew=1, zorder=1)
        bad = [r for r in sw.rows if status(r) in ("unstable", "failed")
               or (status(r) == "not converged" and not is_num(r.get(key)))]
        bt = [r["case_seconds"] for r in bad if is_num(r.get("case_seconds"))]
        if bt:
            ax.plot(bt, [0.97] * len(bt), "x", color="#d62728", ms=8, mew=2,
                    transform=ax.get_xaxis_transform(), clip_on=False,
                    label="unstable / failed / unmeasured (top edge)")
        bad_drawn += [r for r in bad if all(r is not b for b in bad_drawn)]
        ax.set_xscale("log")
        ax.set_yscale("log")
        if pts:
            lo, hi = min(max(p[1], floor) for p in pts), max(p[1] for p in pts)
            ax.set_ylim(lo / 2, max(hi, lo) * 4)  # headroom for the top-edge crosses
        if lkeys:  # front first: its labels win where labels would overlap
            chosen = pts if len(pts) <= LABEL_ALL_POINTS else front
            on_front = {id(q[2]) for q in front}
            labels_of[ax] = [((t, max(e, floor)), ", ".join(
                text(sw.value(r, k)) if len(lkeys) == 1 else short_value(k, sw.value(r, k))
                for k in lkeys if sw.value(r, k) is not None))
                for t, e, r in sorted(chosen, key=lambda p: id(p[2]) not in on_front)]
        log_ticks(ax.xaxis, ax.get_xlim())
        log_ticks(ax.yaxis, ax.get_ylim())
        ax.set_xlabel("case wall time (s)")
        ax.set_ylabel(f"|{name} error| (relative)")
        ax.grid(alpha=0.3, which="both")
    handles, labels = axes[0].get_legend_handles_labels()
    h2, l2 = axes[1].get_legend_handles_labels()
    for h, lab in zip(h2, l2):
        if lab not in labels:
            handles.append(h)
            labels.append(lab)
    axd["legend"].axis("off")
    axd["legend"].legend(handles, labels, fontsize=7, loc="center", ncol=min(len(labels), 4),
                         frameon=False, title=", ".join(gkeys) if gkeys else None,
                         title_fontsize=7)
    if labels_of:
        fig.canvas.draw()  # the layout, so that label_points measures final pixels
        for ax, items in labels_of.items():
            label_points(ax, items)
    name = save_png(fig, sw.path, "speed_accuracy.png")
    glabel = (f"colour and marker: `{', '.join(gkeys)}`" if gkeys else "one group")
    llabel = ""
    if lkeys:
        llabel = f"; labels: {', '.join(f'`{k}`' for k in lkeys)}" + (
            " (on the Pareto front only)" if len(measured) > LABEL_ALL_POINTS else "")
    doc.figure(name, "Speed against accuracy",
               f"Wall time of each case (`case_seconds`) against |E error| (left) and |{nu_label}"
               f" error| (right, `report.nu_measure` = {opts.nu_measure}), errors against the "
               f"input; {glabel}{llabel}. The black steps join the Pareto front (stable, "
               f"converged cases not beaten in both time and error by another). Red crosses on "
               f"the top edge: unstable or failed cases, at their wall time."
               + (f" Zero errors ({', '.join(floors)}) are drawn at the bottom of the axis."
                  if floors else "") + f" {sw.caption_tail}")

    members = {}
    for name_, front in fronts.items():
        for t, e, r in front:
            members.setdefault(id(r), (r, []))[1].append(name_)
    if members:
        doc.heading(3, "Pareto front")
        rows = [(r["case"], *(text(sw.value(r, k)) for k in sw.varied), seconds(r["case_seconds"]),
                 pct(r.get("dem.E_error")), pct(r.get(nu_key)), ", ".join(which))
                for r, which in sorted(members.values(), key=lambda m: m[0]["case_seconds"])]
        doc.table(("case", *(f"`{k}`" for k in sw.varied), "seconds", "E error",
                   f"{nu_label} error", "on the front of"), rows,
                  numeric_from=1 + len(sw.varied))
    if bad_drawn:
        bad_drawn.sort(key=lambda r: str(r["case"]))
        doc.heading(3, "Unstable, failed or unmeasured cases")
        rows = [(r["case"], *(text(sw.value(r, k)) for k in sw.varied), status_cell(r),
                 text(r.get("dem.instability")) if r.get("dem.instability") else "—",
                 seconds(r.get("case_seconds"))) for r in bad_drawn]
        doc.table(("case", *(f"`{k}`" for k in sw.varied), "outcome", "instability", "seconds"),
                  rows, numeric_from=99)
    return name


def fem_entries(rows):
    """The group's FEM solutions by DoFs; cases with the same DoFs and E_macro (the same FEM
    run again, e.g. beside different DEM laws) become one entry [row, case ids]."""
    out = []
    for r in sorted(rows, key=lambda r: r["fem.dofs"]):
        same = next((e for e in out if e[0]["fem.dofs"] == r["fem.dofs"] and
                     abs(e[0]["fem.E_macro"] - r["fem.E_macro"])
                     <= 1e-9 * abs(r["fem.E_macro"])), None)
        if same:
            same[1].append(str(r["case"]))
        else:
            out.append([r, [str(r["case"])]])
    return out


def section_fem(doc, sw, opts):
    any_dem = any(is_num(r.get("dem.E_error")) for r in sw.rows)
    fem = [r for r in sw.rows if status(r) != "failed" and is_num(r.get("fem.dofs"))
           and is_num(r.get("fem.E_macro"))]
    if not fem or (any_dem and opts.fem_reference is None):
        return None
    fem_keys = [k for k in sw.varied if k not in MESH_KEYS  # what the FEM sees, not its mesh
                and not k.startswith(("dem.", "packing.", "measure.", "output."))
                and len(distinct(text(sw.value(r, k)) for r in fem)) > 1]
    gkeys = opts.group if opts.group is not None else fem_keys
    groups = distinct(sw.combo(r, gkeys) for r in fem)
    mixed = [k for k in fem_keys if k not in gkeys and any(
        len(distinct(sw.value(r, k) for r in fem if sw.combo(r, gkeys) == g)) > 1
        for g in groups)]
    ref_numeric = isinstance(opts.fem_reference, float)
    doc.heading(2, "FEM: DoFs against error")
    time_key = "fem.wall_seconds" if all(is_num(r.get("fem.wall_seconds")) for r in fem) \
        else "case_seconds"
    fig, axes = plt.subplots(1, 2, figsize=(WIDTH_IN, 0.44 * WIDTH_IN), layout="constrained")
    table, refs, singles, errors_all, merged = [], [], [], [], False
    for gi, g in enumerate(groups):
        entries = fem_entries([r for r in fem if sw.combo(r, gkeys) == g])
        merged = merged or any(len(c) > 1 for _, c in entries)
        lab = group_label(gkeys, g)
        if ref_numeric:
            ref, pts = opts.fem_reference, entries
        else:
            ref_row, ref_cases = entries[-1]
            ref, pts = ref_row["fem.E_macro"], entries[:-1]
            refs.append(f"{lab}: case{'s' if len(ref_cases) > 1 else ''} {', '.join(ref_cases)} "
                        f"({ref_row['fem.dofs']} DoFs)")
            if not pts:
                singles.append(lab)
        errs = [abs(r["fem.E_macro"] - ref) / abs(ref) for r, _ in pts]
        errors_all += errs
        prev = None
        for (r, cases), e in zip(pts, errs):
            order = None
            if (prev is not None and prev[1] > 0 and e > 0
                    and r["fem.dofs"] != prev[0]["fem.dofs"]):  # Q1 and Q2 at equal DoFs: no order
                order = -3 * math.log(e / prev[1]) / math.log(r["fem.dofs"] / prev[0]["fem.dofs"])
            table.append((lab, ", ".join(cases), str(r["fem.dofs"]), text(r.get("fem.cells")),
                          val(r["fem.E_macro"], "Pa", True), f"{100 * e:.4f} %",
                          f"{order:.2f}" if order is not None else "—", pct(r.get("fem.E_error")),
                          seconds(r.get(time_key))))
            prev = (r, e)
        if not ref_numeric:
            table.append((lab, ", ".join(ref_cases), str(ref_row["fem.dofs"]),
                          text(ref_row.get("fem.cells")), val(ref, "Pa", True), "reference", "—",
                          pct(ref_row.get("fem.E_error")), seconds(ref_row.get(time_key))))
        colour, marker = COLOURS[gi % len(COLOURS)], MARKERS[gi % len(MARKERS)]
        if pts:
            axes[0].plot([r["fem.dofs"] for r, _ in pts], errs, "-", marker=marker, color=colour,
                         label=lab)
        axes[1].plot([r["fem.dofs"] for r, _ in entries], [r.get(time_key) for r, _ in entries],
                     "-", marker=marker, color=colour, label=lab)
    floor = log_floor(errors_all)
    for line in axes[0].get_lines():
        line.set_ydata(np.maximum(np.asarray(line.get_ydata(), dtype=float), floor))
    nd = np.array([r["fem.dofs"] for r in fem], dtype=float)
    for ax, ylabel in ((axes[0], "|E_macro − reference| / reference"),
                       (axes[1], f"wall time (s, {time_key})")):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlim(nd.min() / 1.5, nd.max() * 1.5)
        ax.set_xlabel("FEM DoFs")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3, which="both")
        if ax.get_lines():
            ax.legend(fontsize=7, title=", ".join(gkeys) if gkeys else None, title_fontsize=7)
            log_ticks(ax.yaxis, ax.get_ylim())
        log_ticks(ax.xaxis, ax.get_xlim())
    if not errors_all:
        axes[0].text(0.5, 0.5, "no case besides the references", transform=axes[0].transAxes,
                     ha="center", va="center", color="0.4")
    name = save_png(fig, sw.path, "fem_convergence.png")
    refdesc = (f"the given `report.fem_reference` = {val(opts.fem_reference, 'Pa')}"
               if ref_numeric else "each group's finest case (most DoFs), which is left out of "
               "the left panel: " + "; ".join(refs))
    doc.figure(name, "FEM DoFs against error",
               f"Left: relative difference of the FEM's E_macro from the reference against the "
               f"DoFs, per group ({', '.join(f'`{k}`' for k in gkeys) or 'one group'}); the "
               f"reference is {refdesc}."
               + (" Zero differences are drawn at the bottom of the axis."
                  if any(e == 0 for e in errors_all) else "")
               + f" Right: wall time (`{time_key}`) against the DoFs. {sw.caption_tail}")
    if mixed:
        doc.warning(f"`report.group` = {json.dumps(gkeys)} puts cases with different "
                    + ", ".join(f"`{k}`" for k in mixed) + " into one curve; "
                    f"`\"group\": {json.dumps(gkeys + mixed)}` would separate them.")
    if singles:
        doc.note("Groups with a single FEM solution (nothing to compare with their own "
                 "reference): " + "; ".join(singles) + ".")
    doc.table((f"group ({', '.join(f'`{k}`' for k in gkeys)})" if gkeys else "group",
               "case", "DoFs", "cells", "E_macro", "vs reference", "order in h",
               "E error vs input", "seconds"), table, numeric_from=2)
    doc.para("Order in h: −3 Δlog(error) / Δlog(DoFs) between a solution and the previous one of "
             "its group (h ∝ DoFs^(−1/3) in 3D)."
             + ("" if ref_numeric else " Against the finest case the last orders are biased "
                "high (its own error is ignored).")
             + (" Cases listed together have the same DoFs and E_macro (the same FEM solution)."
                if merged else ""))
    return name


def section_map(doc, sw, opts):
    m = opts.map
    if not m:
        return []
    xkey, rkeys = m["x"], m["rows"]
    entries = [(r, sw.value(r, xkey)) for r in sw.rows]
    skipped = [r["case"] for r, x in entries if x is None]
    entries = [(r, x) for r, x in entries if x is not None]
    numeric = all(is_num(x) for _, x in entries)
    combos = distinct(sw.combo(r, rkeys) for r, _ in entries)
    varying = [i for i, k in enumerate(rkeys) if len(distinct(text(c[i]) for c in combos)) > 1]
    constant = [f"`{rkeys[i]}` = {text(combos[0][i])}" for i in range(len(rkeys))
                if i not in varying]

    def clabel(c):
        parts = [short_value(rkeys[i], c[i]) for i in varying if c[i] is not None]
        return " · ".join(parts) if parts else "all cases"

    xs_all = sorted(distinct(x for _, x in entries), key=sortable)
    pos = (lambda x: x) if numeric else (lambda x: xs_all.index(x))
    # a positive x over two decades or more (mass scaling, tolerances) is drawn on a log axis
    log_x = numeric and min(xs_all) > 0 and max(xs_all) / min(xs_all) >= 50
    # the map itself: the distinct x values evenly spaced (close values stay apart), unless many
    grid = len(xs_all) <= 40 or not numeric
    mpos = (lambda x: xs_all.index(x)) if grid else pos
    doc.heading(2, f"Stability map along `{xkey}`")
    made = []

    # the map
    n = len(combos)
    fig, ax = plt.subplots(figsize=(WIDTH_IN, 1.25 + 0.34 * n), layout="constrained")
    cells, shared = {}, 0
    for r, x in entries:
        cells.setdefault((combos.index(sw.combo(r, rkeys)), text(x)), []).append(r)
    seen = set()
    for (ci, _), rs in cells.items():
        if len(rs) > 1:
            shared += 1
        for k, r in enumerate(rs):
            x = sw.value(r, xkey)
            y = ci + (0 if len(rs) == 1 else (k - (len(rs) - 1) / 2) * min(0.6 / len(rs), 0.2))
            s = status(r)
            if s == "no DEM":
                continue
            mk, col, lab = STATUS_STYLE[s]
            fill = {"mfc": col} if s in ("ok", "not converged", "failed") else {}
            ax.plot(mpos(x), y, ls="none", marker=mk, color=col, ms=8 if s != "unstable" else 9,
                    mew=2 if s == "unstable" else 1, **fill,
                    label=lab if s not in seen else None)
            seen.add(s)
            if s == "unstable" and r.get("dem.unstable_step") is not None:
                ax.annotate(str(r["dem.unstable_step"]), (mpos(x), y), xytext=(0, -7),
                            textcoords="offset points", ha="center", va="top", fontsize=6.5,
                            color=col)
    ax.set_yticks(range(n))
    ax.set_yticklabels([clabel(c) for c in combos], fontsize=8)
    ax.set_ylim(n - 0.45, -0.7)
    if grid:
        ax.set_xticks(range(len(xs_all)))
        ax.set_xticklabels([text(x) for x in xs_all], fontsize=8,
                           rotation=0 if len(xs_all) <= 20 else 90)
        ax.set_xlim(-0.5, len(xs_all) - 0.5)
    elif log_x:
        ax.set_xscale("log")
        ax.set_xlim(min(xs_all) / 1.15, max(xs_all) * 1.15)
    else:
        span = (max(xs_all) - min(xs_all)) or 1.0
        ax.set_xlim(min(xs_all) - 0.04 * span, max(xs_all) + 0.04 * span)
    ax.set_xlabel(xkey + (" (its values evenly spaced)" if grid and numeric else ""))
    ylabel = " · ".join(rkeys[i] for i in varying)
    if varying and len(ylabel) <= 30:
        ax.set_ylabel(ylabel, fontsize=8)
    ax.grid(axis="x", alpha=0.3)
    ax.legend(fontsize=7, loc="lower left", bbox_to_anchor=(0, 1.0), ncol=4, frameon=False)
    made.append(save_png(fig, sw.path, "stability_map.png"))
    doc.figure(made[-1], "Stability map",
               f"Outcome of every case along `{xkey}`"
               + (" (its distinct values evenly spaced)" if grid and numeric else "")
               + ", one line per combination of "
               + (" · ".join(f"`{k}`" for k in rkeys) if rkeys else "(no row keys)")
               + (f" (the same in every case: {', '.join(constant)})" if constant else "")
               + ". Green: stable and converged; red cross: unstable, with the step at which it "
               "blew up; orange: finished without converging (`dem.converged` false, or the "
               "static solver's fixed point not reached); dark X: the case failed."
               + (f" {shared} cell(s) hold more than one case (drawn side by side: other varied "
                  f"keys differ)." if shared else "")
               + (f" Cases without `{xkey}`: {', '.join(skipped)}." if skipped else "")
               + f" {sw.caption_tail}")

    # the measured boundary
    has_gain = any(is_num(r.get("dem.feedback_gain")) for r, _ in entries)
    brows = []
    for c in combos:
        rs = [(r, x) for r, x in entries if sw.combo(r, rkeys) == c]
        by = {s: sorted(distinct(x for r, x in rs if status(r) == s), key=sortable)
              for s in ("ok", "unstable", "not converged", "failed")}
        listing = lambda xs: ", ".join(text(x) for x in xs) or "—"  # noqa: E731
        if numeric:
            hi_ok = max(by["ok"]) if by["ok"] else None
            lo_bad = min(by["unstable"]) if by["unstable"] else None
            if hi_ok is not None and lo_bad is not None and hi_ok > lo_bad:
                remark = "stable again above the smallest unstable x"
            elif by["ok"] and not by["unstable"]:
                remark = "no unstable case"
            elif by["unstable"] and not by["ok"]:
                remark = "no stable case"
            else:
                remark = ""
            row = [clabel(c), str(len(rs)), text(hi_ok), text(lo_bad)]
        else:
            remark = ""
            row = [clabel(c), str(len(rs)), listing(by["ok"]), listing(by["unstable"])]
        row += [listing(by["not converged"]), listing(by["failed"])]
        if has_gain:
            g = sorted(((x, r["dem.feedback_gain"]) for r, x in rs
                        if is_num(r.get("dem.feedback_gain"))), key=lambda p: sortable(p[0]))
            gains = [v for _, v in g]
            row.append(f"{min(gains):.4g} – {max(gains):.4g}" if gains else "—")
            cross = None
            if numeric:
                for (x0, g0), (x1, g1) in zip(g, g[1:]):
                    if (g0 - 1) * (g1 - 1) <= 0 and g0 != g1:
                        cross = x0 + (1 - g0) * (x1 - x0) / (g1 - g0)
                        break
            row.append(val(cross) if cross is not None else
                       "—" if not gains else
                       "below 1 throughout" if max(gains) < 1 else
                       "above 1 throughout" if min(gains) > 1 else "—")
        row.append(remark)
        brows.append(row)
    head = ["row", "cases"] + (["largest stable x", "smallest unstable x"] if numeric
                               else ["stable at", "unstable at"])
    head += ["not converged at", "failed at"]
    if has_gain:
        head += ["feedback gain", "gain = 1 at"]
    head.append("remark")
    doc.heading(3, "Measured boundary")
    doc.table(head, brows, numeric_from=2)
    doc.para(f"x is `{xkey}`. Stable means `dem.stable` and converged; the boundary lies between "
             f"the largest stable and the smallest unstable x of each row."
             + (" Gain = 1 at: where the static solver's feedback gain (`dem.feedback_gain`, the "
                "spectral radius of the lagged update) crosses 1, interpolated linearly."
                if has_gain else ""))

    # feedback gain
    if has_gain and numeric:
        fig, ax = plt.subplots(figsize=(WIDTH_IN, 0.42 * WIDTH_IN), layout="constrained")
        for ci, c in enumerate(combos):
            g = sorted((x, r["dem.feedback_gain"], status(r)) for r, x in entries
                       if sw.combo(r, rkeys) == c and is_num(r.get("dem.feedback_gain")))
            if not g:
                continue
            col, mk = COLOURS[ci % len(COLOURS)], MARKERS[ci % len(MARKERS)]
            ax.plot([p[0] for p in g], [p[1] for p in g], "-", marker=mk, ms=5, color=col,
                    lw=1.2, label=clabel(c))
            off = [(x, v) for x, v, s in g if s != "ok"]
            if off:
                ax.plot(*zip(*off), ls="none", marker=mk, ms=5, mec=col, mfc="white")
        ax.axhline(1, color="k", lw=1, ls="--", label="gain 1 (the plain iteration diverges above)")
        xx = np.geomspace(min(xs_all), max(xs_all), 200) if log_x \
            else np.linspace(min(xs_all), max(xs_all), 200)
        if log_x:
            ax.set_xscale("log")
        styles = [":", "-.", (0, (5, 2)), (0, (1, 1))]
        for k, (label, expr, code) in enumerate(opts.theory):
            yy = evaluate(code, xx, expr, f"report.theory[{k}].expression")
            ax.plot(xx, yy, color="0.35", lw=1.3, ls=styles[k % len(styles)],
                    label=f"{label} ({expr})")
        ax.set_xlabel(xkey)
        ax.set_ylabel("feedback gain (static solver)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1))
        made.append(save_png(fig, sw.path, "stability_gain.png"))
        doc.figure(made[-1], "Feedback gain",
                   f"The static solver's measured feedback gain (`dem.feedback_gain`: the spectral "
                   f"radius of the lagged update, 40 power iterations) against `{xkey}`, per row "
                   f"of the map; hollow markers: not a stable, converged case. Below the dashed "
                   f"line at 1 the plain fixed-point iteration contracts."
                   + (" Grey: `report.theory`." if opts.theory else "") + f" {sw.caption_tail}")
    elif opts.theory:
        doc.note("`report.theory` is drawn on the feedback-gain panel, which needs cases with "
                 "`dem.feedback_gain` (static solver) and a numeric x: not drawn.")

    # errors of the stable cases
    ok = [(r, x) for r, x in entries if status(r) == "ok"]
    nu_key = f"dem.{opts.nu_measure}_error"
    if any(is_num(r.get("dem.E_error")) for r, _ in ok):
        fig, axes = plt.subplots(1, 2, figsize=(WIDTH_IN, 0.42 * WIDTH_IN), layout="constrained")
        for ax, key, name in ((axes[0], "dem.E_error", "E"),
                              (axes[1], nu_key, NU_MEASURES[opts.nu_measure])):
            for ci, c in enumerate(combos):
                p = sorted(((pos(x), 100 * r[key]) for r, x in ok
                            if sw.combo(r, rkeys) == c and is_num(r.get(key))))
                if p:
                    ax.plot(*zip(*p), "-", marker=MARKERS[ci % len(MARKERS)], ms=5,
                            color=COLOURS[ci % len(COLOURS)], label=clabel(c))
            ax.axhline(0, color="k", lw=0.8)
            ax.set_xlabel(xkey)
            if log_x:
                ax.set_xscale("log")
            ax.set_ylabel(f"{name} error (%)")
            if not numeric:
                ax.set_xticks(range(len(xs_all)))
                ax.set_xticklabels([text(x) for x in xs_all], fontsize=8)
            ax.grid(alpha=0.3)
        axes[1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1))
        made.append(save_png(fig, sw.path, "stability_errors.png"))
        doc.figure(made[-1], "Errors of the stable cases",
                   f"Signed relative errors against the input of the stable, converged cases "
                   f"against `{xkey}`: E (left) and {NU_MEASURES[opts.nu_measure]} (right), per "
                   f"row of the map. {sw.caption_tail}")
    return made


def section_cases(doc, sw, opts):
    doc.heading(2, "All cases")
    nu_keys = [opts.nu_measure] + [k for k in NU_MEASURES if k != opts.nu_measure]
    nu_keys = [k for k in nu_keys if any(f"dem.{k}_error" in r for r in sw.rows)]
    has_dem = any(dem_ran(r) for r in sw.rows)
    has_fem = any(is_num(r.get("fem.dofs")) for r in sw.rows)
    split = len(sw.varied) <= MAX_VARIED_COLUMNS
    # A struck-bar sweep (load.kind = pulse, docs/waves.md): wave speeds, not E and ν.
    waves = any("dem.speed_error" in r or "dem.continuum_speed" in r for r in sw.rows)
    wave_keys = [("dem.speed_error", "front speed"), ("dem.speed_peak_error", "peak speed"),
                 ("dem.speed_long_wave_error", "long-wave speed"),
                 ("compare.dem_exact_displacement_l2_max", "DEM–d'Alembert u L2"),
                 ("compare.displacement_l2_max", "DEM–FEM u L2")]
    wave_keys = [(k, n) for k, n in wave_keys if any(k in r for r in sw.rows)]
    head = ["case"] + ([f"`{k}`" for k in sw.varied] if split else ["values"]) + ["outcome"]
    if waves:
        head += [n for _, n in wave_keys]
    elif has_dem:
        head += ["E error"] + [f"{NU_SHORT[k]} error" for k in nu_keys]
    if has_fem:
        head += ["FEM DoFs", "FEM E error"]
    if has_dem:
        head.append("steps / iterations")
    head.append("seconds")
    rows = []
    for r in sw.rows:
        if split:
            vals = [text(sw.value(r, k)) for k in sw.varied]
        else:
            vals = ["; ".join(f"{k}={text(r[k])}" for k in sw.varied if k in r) or "—"]
        row = [r["case"], *vals, status_cell(r)]
        if waves:
            row += [pct(r.get(k)) if k.startswith("dem.") else text(r.get(k))
                    for k, _ in wave_keys]
        elif has_dem:
            row += [pct(r.get("dem.E_error"))] + [pct(r.get(f"dem.{k}_error")) for k in nu_keys]
        if has_fem:
            row += [text(r.get("fem.dofs")), pct(r.get("fem.E_error"))]
        if has_dem:
            row.append(steps_cell(r))
        row.append(seconds(r.get("case_seconds")))
        rows.append(row)
    doc.table(head, rows, numeric_from=head.index("outcome") + 1)
    doc.para("Errors are relative to the input (value / input − 1)"
             + (": " + "; ".join(f"{NU_SHORT[k]}: {NU_MEASURES[k]}" for k in nu_keys)
                if nu_keys else "")
             + ". Steps: explicit time steps; it.: the static solver's GMRES iterations. "
             "Each case's run is in "
             f"`{os.path.join(os.path.normpath(sw.path), 'cases', 'NNN')}/` and its scene in "
             "`cases/NNN.json`.")


def figure_cases(doc, sw):
    """Fallback when no other figure applies: the wall time of every case by outcome."""
    fig, ax = plt.subplots(figsize=(WIDTH_IN, 0.35 * WIDTH_IN), layout="constrained")
    colours = {"ok": "#2a9d3a", "unstable": "#d62728", "not converged": "#ff8c00",
               "failed": "#333333", "no DEM": "#1f77b4"}
    t = [r.get("case_seconds") if is_num(r.get("case_seconds")) else 0 for r in sw.rows]
    ax.bar(range(len(t)), t, color=[colours[status(r)] for r in sw.rows])
    for s, c in colours.items():
        if any(status(r) == s for r in sw.rows):
            ax.bar([0], [0], color=c, label=s)
    ax.set_xlabel("case")
    ax.set_ylabel("wall time (s)")
    if len(t) <= 40:
        ax.set_xticks(range(len(t)))
        ax.set_xticklabels([r["case"] for r in sw.rows], fontsize=7, rotation=90)
    ax.legend(fontsize=7)
    ax.grid(axis="y", alpha=0.3)
    name = save_png(fig, sw.path, "cases.png")
    doc.figure(name, "Cases", f"Wall time of every case, coloured by outcome (no speed, FEM or "
               f"map figure applies to this sweep). {sw.caption_tail}")
    return name


def section_reproduce(doc, sw):
    doc.heading(2, "How to reproduce")
    d = os.path.normpath(sw.path)
    doc.code(f"build/demfem sweep {sw.source} --out {d}\nbuild/demfem report {d}")
    doc.para(f"Commit {', '.join(sw.commits) or 'unknown'}. This report: "
             f"`/usr/bin/python3 reports/sweep_report.py {d}`.")


# ----------------------------------------------------------------------------------------------

def main(argv):
    if len(argv) != 2:
        raise ReportError("usage: sweep_report.py SWEEP_DIR")
    sw = Sweep(argv[1])
    opts = Options(sw)
    doc = Document()
    section_header(doc, sw)
    if opts.notes:
        doc.markdown_text(opts.notes)
    made = [section_speed(doc, sw, opts), section_fem(doc, sw, opts)]
    made += section_map(doc, sw, opts)
    made = [m for m in made if m]
    if not made:
        made.append(figure_cases(doc, sw))
    section_cases(doc, sw, opts)
    section_reproduce(doc, sw)
    for name in FIGURE_FILES:  # a figure of an earlier report that no longer applies
        p = os.path.join(sw.path, name)
        if name not in made and os.path.exists(p):
            os.remove(p)
    write_report(doc, sw.path, "sweep", f"Sweep: {sw.name}")

if __name__ == "__main__":
    run_report(main, "sweep_report")
