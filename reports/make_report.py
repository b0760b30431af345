#!/usr/bin/python3
"""Writes the verification report of one run directory, as RUN_DIR/report.md and
RUN_DIR/report.html (same content), with its PNG figures beside them in RUN_DIR.

Usage: /usr/bin/python3 reports/make_report.py RUN_DIR

Reads RUN_DIR/summary.json (required), and where present RUN_DIR/dem.h5, fem.h5, compare.h5 and
packing.h5 (docs/formats.md). Sections:
  1. the run: scene, input E and ν, specimen, packing, law, areas, solver, sizes, wall times;
  2. the macro errors in the layout of the paper's Tables 2-3 (DEM and FEM against the input, DEM
     against FEM), and the exact power-diagram area checks (summary `areas`) if computed;
  3. the field comparison (summary `compare`, compare.h5): field errors, rigid motion removed,
     Poisson-field statistics;
  4. figures: deformed mid-slice (paper Figs. 7-8), Poisson field (Figs. 9-10), field-error maps,
     boundary profiles, displacement profiles.
Whatever cannot be produced (unstable DEM, no FEM, no comparison) is skipped and listed as missing.
The HTML is self-contained (inline CSS, no external resources) apart from the PNGs, which it
references by relative path. report.md and report.html are written atomically.
Exit status 1 with one line `make_report: error: ...` if RUN_DIR or summary.json is unusable.
"""
import math
import os

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import EllipseCollection  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402
from report_html import (WIDTH_IN, Document, ReportError, is_num, pct, read_json_in,  # noqa: E402
                         run_report, save_png, val, write_report)

MAGNIFIED_FRACTION = 0.08  # max displacement drawn as this fraction of the box
FIGURE_FILES = ("deformed_shape.png", "poisson_field.png", "field_errors.png",
                "boundary_profiles.png", "profiles.png", "packing_slice.png")
NU_MEASURES = [("nu_diagonal", "ν longest diagonal (Eq. 26)"),
               ("nu_bonds", "ν bond average (Eq. 26)"),
               ("nu_faces", "ν side faces"),
               ("nu_interior", "ν interior fit")]

# The compare.h5 datasets the report reads (the others, e.g. the strain tensors, are not loaded).
COMPARE_DATASETS = (
    [f"spheres/{k}" for k in ("position", "displacement_dem", "displacement_fem",
                              "displacement_error_relative", "stress_error", "nu_dem", "has_nu")]
    + [f"bonds/{k}" for k in ("nu_dem", "nu_fem", "inclined")]
    + [f"profiles/{g}/{k}" for g in ("platen", "side")
       for k in ("distance", "count", "strain_zz_ratio", "stress_zz_ratio", "strain_error",
                 "stress_error", "displacement_error")])
DEM_NU_KEYS = ("position", "nu", "bond_nu", "inclined")  # dem.h5 fallback for the ν figure


# ----------------------------------------------------------------------------------------------
# Number formatting (is_num, pct, val: report_html.py)

def vec(v, unit=""):
    if not isinstance(v, (list, tuple)) or not v:
        return "—"
    return "(" + ", ".join(val(c) for c in v) + ")" + (f" {unit}" if unit else "")


def rel(a, b):
    return a / b - 1 if is_num(a) and is_num(b) and b != 0 else None


def first(*xs):
    """The first value that is a number, else None."""
    return next((x for x in xs if is_num(x)), None)


def get(d, *keys):
    """Nested dict lookup; None where any level is missing."""
    for k in keys:
        if not isinstance(d, dict) or k not in d:
            return None
        d = d[k]
    return d


# ----------------------------------------------------------------------------------------------
# Run data

class Run:
    """Everything the report reads from RUN_DIR; optional parts are None where absent."""

    def __init__(self, path):
        self.path = path
        spath, self.summary = read_json_in(path, "summary.json", "run")
        s = self.summary
        for keys in [("demfem", "scene_file"), ("demfem", "commit"), ("demfem", "scene"),
                     ("demfem", "scene", "material", "E"), ("demfem", "scene", "material", "nu")]:
            if get(s, *keys) is None:
                raise ReportError(f"{spath} has no key {'.'.join(keys)}")
        self.prov = s["demfem"]
        self.scene = self.prov["scene"]
        self.E = self.scene["material"]["E"]
        self.nu = self.scene["material"]["nu"]
        # A packing file may give the box (docs/formats.md, "Imported packings").
        self.box = np.array(get(self.scene, "specimen", "size")
                            or get(s, "packing", "source", "box") or [np.nan] * 3, dtype=float)
        self.dem = s.get("dem")
        self.fem = s.get("fem")
        self.cmp = s.get("compare")
        self.areas = s.get("areas")
        self.dem_stable = bool(self.dem) and self.dem.get("stable", True) is not False
        self.scene_file = self.prov["scene_file"]
        self.commit = self.prov["commit"]
        self.missing = []  # (what, why) for the "missing" section

        self.dem_h5 = self._load("dem.h5", {"position": "spheres/position",
                                            "displacement": "spheres/displacement",
                                            "radius": "spheres/radius", "nu": "spheres/nu",
                                            "bond_nu": "bonds/nu", "inclined": "bonds/inclined"},
                                 wanted=self.dem_stable)
        self.fem_h5 = self._load("fem.h5", {"position": "points/position",
                                            "displacement": "points/displacement"},
                                 wanted=bool(self.fem))
        self.cmp_h5 = self._load_compare()
        packing = self._load("packing.h5", {"radius": "spheres/radius",
                                            "position": "spheres/position"}, wanted=False)
        self.radius = first_array(get_arr(self.dem_h5, "radius"), get_arr(packing, "radius"))
        self.position = first_array(get_arr(self.cmp_h5, "spheres/position"),
                                    get_arr(self.dem_h5, "position"),
                                    get_arr(self.fem_h5, "position"),
                                    get_arr(packing, "position"))
        lt = first(get(self.cmp_h5, "attrs", "layer_thickness"), get(self.cmp, "layer_thickness"))
        if lt is None and self.radius is not None:
            lt = 2 * float(np.mean(self.radius))
        if lt is None:
            lt = get(self.scene, "packing", "diameter")
        self.layer = lt
        self.caption_tail = f"Scene `{self.scene_file}`, commit {self.commit}."

    def _load(self, name, datasets, wanted):
        """Reads the named datasets of RUN_DIR/name into a dict; None if the file is absent
        (recorded as missing when wanted). A file that exists but is unreadable is an error."""
        p = os.path.join(self.path, name)
        if not os.path.exists(p):
            if wanted:
                self.missing.append((name, "file not in the run directory"))
            return None
        out = {}
        try:
            with h5py.File(p, "r") as f:
                for key, ds in datasets.items():
                    if ds in f:
                        out[key] = f[ds][...]
                    elif wanted:
                        self.missing.append((f"{name}:/{ds}", "dataset not in the file"))
        except OSError as e:
            raise ReportError(f"{p} is unreadable: {e}") from None
        return out

    def _load_compare(self):
        p = os.path.join(self.path, "compare.h5")
        if not os.path.exists(p):
            self.missing.append(("compare.h5", "no field comparison in this run"))
            return None
        out = {"attrs": {}}
        try:
            with h5py.File(p, "r") as f:
                for name in COMPARE_DATASETS:
                    if name in f and isinstance(f[name], h5py.Dataset):
                        out[name] = f[name][...]
                for k, v in f.attrs.items():
                    v = np.asarray(v)
                    out["attrs"][k] = float(v.ravel()[0]) if v.size == 1 and v.dtype.kind in "fiu" \
                        else v
        except OSError as e:
            raise ReportError(f"{p} is unreadable: {e}") from None
        return out

    def need(self, d, name, keys, what):
        """The arrays d[k] for k in keys, or None (recording that `what` misses them)."""
        if d is None:
            return None
        absent = [k for k in keys if k not in d]
        if absent:
            self.missing.append((what, f"{name} lacks " + ", ".join(f"/{k}" for k in absent)))
            return None
        return [d[k] for k in keys]


def get_arr(d, key):
    return None if d is None else d.get(key)


def first_array(*arrs):
    return next((a for a in arrs if a is not None), None)


# ----------------------------------------------------------------------------------------------
# Figure helpers

def mid_slice(pos, layer, Ly):
    """Mask of the spheres within half a layer of the y-plane, nearest Ly/2, that holds centres.
    The tolerance keeps a lattice's neighbouring planes (exactly half a layer away) out."""
    y0 = pos[np.argmin(np.abs(pos[:, 1] - Ly / 2)), 1]
    return np.abs(pos[:, 1] - y0) < 0.5 * layer * (1 - 1e-6), y0


def slice_radius(run, mask, pos, y0):
    """Radius of each slice sphere's cross-section with the plane y = y0 (at least 40 % of it)."""
    r = run.radius[mask] if run.radius is not None and len(run.radius) == len(pos) \
        else np.full(mask.sum(), 0.5 * run.layer)
    return np.sqrt(np.maximum(r ** 2 - (pos[mask, 1] - y0) ** 2, (0.4 * r) ** 2))


def draw_spheres(ax, x, z, r, c, cmap, vmin, vmax):
    coll = EllipseCollection(2 * r, 2 * r, np.zeros_like(r), units="xy",
                             offsets=np.column_stack([x, z]), offset_transform=ax.transData,
                             cmap=cmap, linewidths=0)
    coll.set_array(np.asarray(c))
    coll.set_clim(vmin, vmax)
    ax.add_collection(coll)
    return coll


def frame_axes(ax, box, margin=0.1):
    m = margin * max(box[0], box[2])
    ax.set_xlim(-m, box[0] + m)
    ax.set_ylim(-m, box[2] + m)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")


def box_outline(ax, box, **kw):
    ax.add_patch(Rectangle((0, 0), box[0], box[2], fill=False, **kw))


def save(fig, run, name):
    """Saves atomically into RUN_DIR/name."""
    return save_png(fig, run.path, name)


def nice(x):
    """x rounded to 2 significant digits (for the magnification factor)."""
    if x <= 0 or not math.isfinite(x):
        return 1.0
    e = math.floor(math.log10(x)) - 1
    return round(x / 10 ** e) * 10 ** e


# ----------------------------------------------------------------------------------------------
# Figures. Each returns (file, alt, caption) or None after recording why it was skipped.

def figure_deformed(run):
    """Deformed mid-slice, DEM beside FEM (the paper's Figs. 7-8)."""
    panels = []  # (title, displacement array over all spheres)
    c = run.cmp_h5
    if c is not None and "spheres/displacement_dem" in c and "spheres/position" in c:
        pos = c["spheres/position"]
        frame = "rigid motion fitted by the comparison removed from the DEM"
        if run.dem_stable:
            panels.append(("DEM", c["spheres/displacement_dem"]))
        if "spheres/displacement_fem" in c:
            panels.append(("FEM", c["spheres/displacement_fem"]))
    else:
        pos = run.position
        frame = "raw displacements (no comparison: no rigid motion removed)"
        if run.dem_h5 and "displacement" in run.dem_h5:
            panels.append(("DEM", run.dem_h5["displacement"]))
        if run.fem_h5 and "displacement" in run.fem_h5:
            panels.append(("FEM", run.fem_h5["displacement"]))
    if not panels or pos is None or run.layer is None:
        run.missing.append(("deformed-shape figure", "no stable DEM or FEM displacement field"))
        return None
    box = run.box
    umax = max(float(np.linalg.norm(u, axis=1).max()) for _, u in panels)
    mag = nice(MAGNIFIED_FRACTION * box.max() / umax) if umax > 0 else 1.0
    mask, y0 = mid_slice(pos, run.layer, box[1])
    r = slice_radius(run, mask, pos, y0)
    vmax = max(float(np.linalg.norm(u[mask], axis=1).max()) for _, u in panels) * 1e6
    height = WIDTH_IN / len(panels) * 0.95 + 0.4
    fig, axes = plt.subplots(1, len(panels), figsize=(WIDTH_IN, height), squeeze=False,
                             layout="constrained")
    for ax, (title, u) in zip(axes[0], panels):
        us = u[mask]
        coll = draw_spheres(ax, pos[mask, 0] + mag * us[:, 0], pos[mask, 2] + mag * us[:, 2], r,
                            np.linalg.norm(us, axis=1) * 1e6, "viridis", 0, vmax)
        box_outline(ax, box, ec="k", ls="--", lw=1)
        frame_axes(ax, box)
        ax.set_title(f"{title}, ×{mag:g}")
    fig.colorbar(coll, ax=axes[0].tolist(), label="|u| (µm)", shrink=0.8)
    name = save(fig, run, "deformed_shape.png")
    what = " beside ".join(t for t, _ in panels)
    return (name, "Deformed mid-slice",
            f"Deformed shape of the mid-slice ({mask.sum()} spheres with |y − {y0:.4g} m| < half "
            f"a layer, {run.layer:.3g} m), {what}: each sphere drawn at its centre + {mag:g} × its "
            f"displacement (magnification chosen so the largest displacement is "
            f"{100 * MAGNIFIED_FRACTION:.0f} % of the box), coloured by |u|; dashed: the "
            f"undeformed box. {frame[0].upper() + frame[1:]}. {run.caption_tail}")


def figure_poisson(run):
    """Per-sphere ν on the mid-slice and the per-bond ν histogram (the paper's Figs. 9-10)."""
    if not run.dem_stable:
        return None
    c = run.cmp_h5
    if c is not None:
        got = run.need(c, "compare.h5", ["spheres/position", "spheres/nu_dem", "spheres/has_nu",
                                         "bonds/nu_dem", "bonds/inclined"],
                       "Poisson-field figure")
        if got is None:
            return None
        pos, nus, has, bnu, incl = got
        bnu_fem = c.get("bonds/nu_fem")
        source = "compare.h5"
    elif run.dem_h5 and all(k in run.dem_h5 for k in DEM_NU_KEYS):
        pos, nus, bnu, incl = (run.dem_h5[k] for k in DEM_NU_KEYS)
        has = (nus != 0).astype(float)
        bnu_fem = None
        source = "dem.h5 (no comparison, so no FEM histogram)"
    else:
        run.missing.append(("Poisson-field figure", "no per-sphere ν (compare.h5 or dem.h5)"))
        return None
    if not (has == 1).any() and not (incl == 1).any():
        run.missing.append(("Poisson-field figure", "no inclined bonds, so no Eq. 26 ν"))
        return None
    nu = run.nu
    mask, y0 = mid_slice(pos, run.layer, run.box[1])
    r = slice_radius(run, mask, pos, y0)
    sel = has[mask] == 1
    vals = nus[mask][sel]
    spread = max(float(np.max(np.abs(vals - nu))) if vals.size else 0.0, 1e-6 * max(nu, 1e-3))
    fig, ax = plt.subplots(1, 2, figsize=(WIDTH_IN, 0.5 * WIDTH_IN), layout="constrained",
                           gridspec_kw={"width_ratios": [1.1, 1]})
    if (~sel).any():
        draw_spheres(ax[0], pos[mask, 0][~sel], pos[mask, 2][~sel], r[~sel],
                     np.zeros((~sel).sum()), "Greys", 0, 4)
    coll = draw_spheres(ax[0], pos[mask, 0][sel], pos[mask, 2][sel], r[sel], vals, "RdBu_r",
                        nu - spread, nu + spread)
    box_outline(ax[0], run.box, ec="k", lw=0.8)
    frame_axes(ax[0], run.box, margin=0.03)
    ax[0].set_title(f"sphere ν, mid-slice (input {nu:g})")
    fig.colorbar(coll, ax=ax[0], label="ν", shrink=0.85)

    b_dem = bnu[incl == 1]
    b_fem = bnu_fem[incl == 1] if bnu_fem is not None else None
    both = b_dem if b_fem is None else np.concatenate([b_dem, b_fem])
    both = both[np.isfinite(both)]
    lo, hi = np.percentile(both, [0.5, 99.5]) if both.size else (nu - 0.1, nu + 0.1)
    lo, hi = min(lo, nu), max(hi, nu)
    if hi - lo < 1e-9:
        lo, hi = nu - 0.01, nu + 0.01
    bins = np.linspace(lo, hi, 81)
    if b_dem.size:
        ax[1].hist(np.clip(b_dem, lo, hi), bins=bins, histtype="stepfilled", alpha=0.55,
                   label=f"DEM (mean {np.nanmean(b_dem):.4f})")
        if b_fem is not None:
            ax[1].hist(np.clip(b_fem, lo, hi), bins=bins, histtype="step", lw=1.5, color="C1",
                       label=f"FEM (mean {np.nanmean(b_fem):.4f})")
        ax[1].set_yscale("log")
    ax[1].axvline(nu, color="k", ls="--", lw=1, label=f"input ν = {nu:g}")
    ax[1].set_xlabel("per-bond ν (Eq. 26)")
    ax[1].set_ylabel("inclined bonds (log scale)")
    ax[1].legend(fontsize=8, loc="upper left")
    ax[1].set_title(f"{b_dem.size} inclined bonds", fontsize=9)
    name = save(fig, run, "poisson_field.png")
    clipped = np.mean((both < lo) | (both > hi)) if both.size else 0
    return (name, "Poisson field",
            f"Poisson field. Left: per-sphere ν (mean Eq. 26 ν of its inclined bonds) on the "
            f"mid-slice (y = {y0:.4g} m), colour centred on the input ν = {nu:g}; grey: spheres "
            f"without inclined bonds. Right: histogram of the per-bond ν of the inclined bonds, DEM"
            f"{' against the FEM displacement field' if b_fem is not None else ''}, input ν "
            f"dashed; range = 0.5–99.5 percentiles, the {100 * clipped:.2f} % outside are counted "
            f"in the end bins. Source: {source}. {run.caption_tail}")


def figure_field_errors(run):
    """Relative displacement error and stress error on the mid-slice."""
    if not run.dem_stable or run.cmp_h5 is None:
        return None
    got = run.need(run.cmp_h5, "compare.h5", ["spheres/position",
                                              "spheres/displacement_error_relative",
                                              "spheres/stress_error"], "field-error figure")
    if got is None:
        return None
    pos, ue, se = got
    mask, y0 = mid_slice(pos, run.layer, run.box[1])
    r = slice_radius(run, mask, pos, y0)
    fig, ax = plt.subplots(1, 2, figsize=(WIDTH_IN, 0.48 * WIDTH_IN), layout="constrained")
    for a, v, title in [(ax[0], ue, "displacement error (% of max|u_FEM|)"),
                        (ax[1], se, "stress error (% of RMS ‖σ_FEM‖)")]:
        vs = 100 * v[mask]
        vmax = float(np.nanmax(vs)) if vs.size and np.nanmax(vs) > 0 else 1.0
        coll = draw_spheres(a, pos[mask, 0], pos[mask, 2], r, vs, "magma_r", 0, vmax)
        box_outline(a, run.box, ec="k", lw=0.8)
        frame_axes(a, run.box, margin=0.03)
        a.set_title(title, fontsize=9)
        fig.colorbar(coll, ax=a, label="%", shrink=0.85)
    name = save(fig, run, "field_errors.png")
    return (name, "Field errors",
            f"Field errors of the DEM against the FEM at the sphere centres of the mid-slice "
            f"(y = {y0:.4g} m): left, displacement error (rigid motion removed) relative to the "
            f"largest FEM displacement; right, Frobenius norm of the stress difference relative to "
            f"the RMS FEM stress norm. {run.caption_tail}")


def figure_boundary_profiles(run):
    """DEM/FEM ratios against the platen distance, errors against the side distance."""
    if not run.dem_stable or run.cmp_h5 is None:
        return None
    c = run.cmp_h5
    pl = run.need(c, "compare.h5", [f"profiles/platen/{k}" for k in
                                    ("distance", "strain_zz_ratio", "stress_zz_ratio")],
                  "boundary-profile figure")
    sd = run.need(c, "compare.h5", [f"profiles/side/{k}" for k in
                                    ("distance", "strain_error", "stress_error",
                                     "displacement_error")], "boundary-profile figure")
    if pl is None or sd is None:
        return None
    lt = run.layer
    layers = first(c["attrs"].get("interior_layers"), get(run.cmp, "interior_layers"))

    def counted(group, arrays):
        n = c.get(f"profiles/{group}/count")
        if n is None:
            return arrays
        return [np.where(n > 0, a, np.nan) for a in arrays]

    fig, ax = plt.subplots(1, 2, figsize=(WIDTH_IN, 0.42 * WIDTH_IN), layout="constrained")
    d, ezz, szz = counted("platen", pl)
    ax[0].axhline(1, color="k", lw=0.8)
    ax[0].plot(d / lt, ezz, "o-", ms=3, label="strain ε_zz DEM/FEM")
    ax[0].plot(d / lt, szz, "s-", ms=3, label="stress σ_zz DEM/FEM")
    ax[0].set_xlabel("distance from the nearer platen (layers)")
    ax[0].set_ylabel("DEM / FEM (1 = exact)")
    ax[0].set_title("towards the platens", fontsize=9)
    d, ee, se, ue = counted("side", sd)
    ax[1].plot(d / lt, 100 * ee, "o-", ms=3, label="strain error")
    ax[1].plot(d / lt, 100 * se, "s-", ms=3, label="stress error")
    ax[1].plot(d / lt, 100 * ue, "^-", ms=3, label="displacement error")
    ax[1].set_xlabel("distance from the nearest side face (layers)")
    ax[1].set_ylabel("error (%)")
    ax[1].set_ylim(bottom=0)
    ax[1].set_title("towards the side faces", fontsize=9)
    for a in ax:
        if layers is not None:
            a.axvline(layers, color="grey", ls=":", lw=1, label=f"interior: ≥ {layers:g} layers")
        a.legend(fontsize=8)
        a.grid(alpha=0.3)
    name = save(fig, run, "boundary_profiles.png")
    return (name, "Boundary profiles",
            f"Boundary profiles, binned by distance in layer thicknesses ({lt:.3g} m, the mean "
            f"sphere diameter). Left: mean DEM ε_zz and σ_zz over the FEM's against the distance "
            f"from the nearer platen. Right: RMS strain, stress and displacement errors against "
            f"the distance from the nearest side face; the dotted line is where the interior "
            f"begins. {run.caption_tail}")


def figure_packing(run):
    """Fallback when no field can be drawn: the undeformed mid-slice of the packing."""
    pos = run.position
    if pos is None or run.layer is None:
        return None
    mask, y0 = mid_slice(pos, run.layer, run.box[1])
    r = slice_radius(run, mask, pos, y0)
    fig, ax = plt.subplots(figsize=(0.6 * WIDTH_IN, 0.6 * WIDTH_IN), layout="constrained")
    draw_spheres(ax, pos[mask, 0], pos[mask, 2], r, np.full(mask.sum(), 0.5), "Greys", 0, 1)
    box_outline(ax, run.box, ec="k", lw=0.8)
    frame_axes(ax, run.box, margin=0.03)
    ax.set_title("undeformed mid-slice (no displacement field)", fontsize=9)
    name = save(fig, run, "packing_slice.png")
    return (name, "Undeformed mid-slice",
            f"The packing's undeformed mid-slice ({mask.sum()} spheres within half a layer, "
            f"{run.layer:.3g} m, of y = {y0:.4g} m), drawn because no displacement field is "
            f"available. {run.caption_tail}")


def figure_displacement_profiles(run):
    """Lateral and axial displacement of every sphere against the continuum's uniform field."""
    if not run.dem_stable or not run.dem_h5 or "displacement" not in run.dem_h5:
        return None
    x, u = run.dem_h5["position"], run.dem_h5["displacement"]
    L, nu = run.box, run.nu
    strain = first(get(run.dem, "strain"), get(run.scene, "load", "strain"), 1e-4)
    fem_u = get_arr(run.fem_h5, "displacement")
    fem_x = get_arr(run.fem_h5, "position")
    fig, ax = plt.subplots(1, 2, figsize=(WIDTH_IN, 0.42 * WIDTH_IN), layout="constrained")
    for k, (a, j) in enumerate([(ax[0], 0), (ax[1], 2)]):
        a.plot(x[:, j] - (L[j] / 2 if j == 0 else 0), (u[:, j] - u[:, j].mean()) / strain, ".",
               ms=2, rasterized=True, label="DEM spheres")
        if fem_u is not None and fem_x is not None:
            a.plot(fem_x[:, j] - (L[j] / 2 if j == 0 else 0),
                   (fem_u[:, j] - fem_u[:, j].mean()) / strain, ".", ms=1, color="C1",
                   rasterized=True, label="FEM at the centres")
    xx = np.linspace(-L[0] / 2, L[0] / 2, 2)
    ax[0].plot(xx, nu * xx, "k-", label=f"continuum ν = {nu:g}")
    ax[0].set_xlabel("x − Lx/2 (m)")
    ax[0].set_ylabel("u_x / ε (m)")
    zz = np.linspace(0, L[2], 2)
    ax[1].plot(zz, -(zz - L[2] / 2), "k-", label="continuum")
    ax[1].set_xlabel("z (m)")
    ax[1].set_ylabel("u_z / ε (m)")
    for a in ax:
        a.legend(fontsize=8, markerscale=4)
        a.grid(alpha=0.3)
    name = save(fig, run, "profiles.png")
    return (name, "Displacement profiles",
            f"Lateral (u_x against x) and axial (u_z against z) displacement of every sphere, "
            f"scaled by the imposed strain ε = {strain:g}, each field's mean translation removed, "
            f"against the continuum's uniform field. {run.caption_tail}")


# ----------------------------------------------------------------------------------------------
# Sections

def section_header(doc, run):
    sc, dem, fem = run.scene, run.dem or {}, run.fem
    if sc.get("description"):
        doc.para(sc["description"])
    if run.dem and not run.dem_stable:
        doc.warning(f"The DEM run became unstable at step {dem.get('unstable_step', '?')}"
                    f" ({dem.get('instability', 'no reason recorded')}): no DEM measurement or "
                    f"DEM field is reported.")
    pk = sc.get("packing", {})
    load = sc.get("load", {})
    rows = [("scene file", f"`{run.scene_file}` (commit {run.commit})"),
            ("input material", f"E = {val(run.E, 'Pa')}, ν = {val(run.nu)}"
             + (f", ρ = {val(sc['material']['density'], 'kg/m³')}"
                if is_num(sc["material"].get("density")) else "")),
            ("specimen", " × ".join(val(v) for v in run.box) + " m"),
            ("packing", f"{pk.get('kind', '—')}"
             + (f", diameter {val(pk['diameter'], 'm')}" if is_num(pk.get("diameter")) else "")),
            ("load", f"{load.get('kind', '—')}, {load.get('platens', '—')} platens, strain "
             f"{val(load.get('strain'))}")]
    if run.dem:
        terms = ", ".join(f"{t} term {'on' if dem[k] else 'off'}"
                          for k, t in [("poisson_term", "Poisson"), ("shear_term", "shear")]
                          if k in dem)
        rows += [("DEM law", f"{dem.get('law', '—')}" + (f" ({terms})" if terms else "")),
                 ("area model", str(dem.get("area_model", "—"))),
                 ("solver", f"{dem.get('solver', '—')}, {dem.get('steps', '—')} steps"
                  + (", converged" if dem.get("converged") else
                     (", not converged" if "converged" in dem else ""))),
                 ("spheres / bonds", f"{dem.get('spheres', '—')} / {dem.get('bonds', '—')}"
                  + (f" (coordination {dem['coordination']:.2f})"
                     if is_num(dem.get("coordination")) else "")),
                 ("DEM wall time", val(dem.get("wall_seconds"), "s"))]
    else:
        rows.append(("DEM", "not run"))
    if fem:
        rows += [("FEM", f"Q{fem.get('degree', '?')}, {fem.get('dofs', '—')} DoFs, "
                         f"{fem.get('cells', '—')} cells, {fem.get('refinements', '—')} "
                         f"refinements, {fem.get('mpi_ranks', '—')} rank(s)"),
                 ("FEM wall time", val(fem.get("wall_seconds"), "s"))]
    else:
        rows.append(("FEM", "not run (`fem` absent from summary.json)"))
    doc.table(("run", ""), rows, numeric_from=99)


def section_verdict(doc, run):
    """The verdict table the report opens with (summary `verdict`, docs/compare.md)."""
    v = run.summary.get("verdict")
    if not isinstance(v, dict):
        doc.note("No verdict in summary.json (a run written before verdicts, or without a DEM).")
        return
    doc.heading(2, "Verdict: " + ("PASS" if v.get("pass") else "FAIL"))
    rows = []
    for r in v.get("rows", []):
        status = r.get("status", "n/a")
        rows.append((r.get("figure", "?"), f"`{r.get('key', '')}`",
                     pct(r["value"]) if is_num(r.get("value")) else "n/a",
                     f"± {pct(r['tolerance'])}".replace("+", "") if is_num(r.get("tolerance"))
                     else "—",
                     {"pass": "pass", "fail": "**FAIL**"}.get(status, "n/a: " + r.get("reason", ""))))
    doc.table(("figure", "summary key", "value", "tolerance", "pass/fail"), rows, numeric_from=2)
    if v.get("reason"):
        doc.warning(v["reason"])


def section_macro(doc, run):
    doc.heading(2, "Macroscopic errors")
    dem, fem, cmp = run.dem or {}, run.fem, run.cmp or {}
    if not run.dem:
        doc.note("No DEM in this run.")
    elif not run.dem_stable:
        doc.note("The DEM is unstable: its columns are empty.")
    ok = run.dem_stable
    fem_E = get(fem, "E_macro")
    fem_nu = get(fem, "nu")

    def row(label, dkey, fem_value, fem_err, cmp_key, unit):
        d = dem.get(dkey) if ok else None
        d_in = first(dem.get(dkey + "_error"), cmp.get(cmp_key + "_error_vs_input"),
                     rel(d, run.E if dkey.startswith("E") else run.nu)) if ok else None
        d_fem = first(cmp.get(cmp_key + "_error_vs_fem"), rel(d, fem_value)) if ok else None
        return (label, val(d, unit, True), pct(d_in), val(fem_value, unit, True), pct(fem_err),
                pct(d_fem))

    rows = [row("E_macro (Eq. 25)", "E_macro", fem_E,
                first(get(fem, "E_error"), rel(fem_E, run.E)), "E", "Pa")]
    for key, label in NU_MEASURES:
        fv = first(get(fem, key), fem_nu)
        fe = first(get(fem, key + "_error"), rel(fv, run.nu)) if is_num(get(fem, key)) \
            else first(get(fem, "nu_error"), rel(fv, run.nu))
        rows.append(row(label, key, fv, fe, key, ""))
    fei = first(get(fem, "E_interior"), fem_E)
    rows.append(row("E interior (platen stress / interior strain)", "E_interior", fei,
                    first(get(fem, "E_interior_error"), rel(fei, run.E)), "E_interior", "Pa"))
    doc.table(("quantity", "DEM", "DEM error vs input", "FEM", "FEM error vs input",
               "DEM vs FEM"), rows)
    doc.para(f"Errors are relative: value / reference − 1, against the input E = {val(run.E, 'Pa')}"
             f" and ν = {val(run.nu)}, or against the FEM. "
             + ("The FEM gives one ν (the continuum's); each DEM measure is compared with it. "
                if fem else "No FEM in this run: the FEM columns are empty.")
             + ("The FEM's E interior is its E_macro (homogeneous field)."
                if fem and not is_num(get(fem, "E_interior")) else ""))
    if isinstance(run.areas, dict) and run.areas:
        doc.heading(3, "Exact power-diagram areas")
        arows = []
        for k, v in run.areas.items():
            if isinstance(v, bool):
                arows.append((k, "yes" if v else "no"))
            elif is_num(v):
                arows.append((k, str(v) if isinstance(v, int) else val(v)))
        doc.table(("key (summary `areas`)", "value"), arows)


def section_compare(doc, run):
    doc.heading(2, "Field comparison")
    c = run.cmp
    if not run.dem_stable:
        doc.note("No field comparison: the DEM has no stable field.")
        return
    if not c:
        doc.note("No field comparison: summary.json has no `compare` object"
                 + ("" if run.cmp_h5 is not None else " and there is no compare.h5")
                 + " (the comparison stage did not run; it needs the FEM).")
        return
    if run.cmp_h5 is None:
        doc.note("compare.h5 is missing: the field figures are not drawn.")
    layers, lt = c.get("interior_layers"), first(c.get("layer_thickness"), run.layer)
    doc.para(f"DEM against FEM at the sphere centres. Interior = spheres at least "
             f"{val(layers)} layers ({val(lt, 'm')} each) from every face: "
             f"{c.get('interior_spheres', '—')} spheres. Displacement errors are relative to the "
             f"FEM's (L2: ‖u_DEM − u_FEM‖ / ‖u_FEM‖; max: largest |u_DEM − u_FEM| / max|u_FEM|); "
             f"strain and stress errors are the RMS over spheres of the Frobenius norm of the "
             f"difference over the RMS of the FEM's norm.")
    rows = [("displacement, L2", pct(c.get("displacement_error_l2")),
             pct(c.get("displacement_error_l2_interior"))),
            ("displacement, max", pct(c.get("displacement_error_max")),
             pct(c.get("displacement_error_max_interior"))),
            ("strain, L2", pct(c.get("strain_error_l2")), pct(c.get("strain_error_l2_interior"))),
            ("stress, L2", pct(c.get("stress_error_l2")), pct(c.get("stress_error_l2_interior"))),
            ("mean σ_zz, DEM vs FEM", pct(c.get("stress_zz_mean_error")), "")]
    doc.table(("field error", "whole specimen", "interior"), rows)
    doc.table(("rigid motion removed from the DEM", "value"),
              [("translation", vec(c.get("rigid_translation"), "m")),
               ("rotation", vec(c.get("rigid_rotation"), "rad"))])
    nrows = [("mean", val(c.get("nu_field_mean"))),
             ("standard deviation", val(c.get("nu_field_std"))),
             ("5th percentile", val(c.get("nu_field_p05"))),
             ("95th percentile", val(c.get("nu_field_p95"))),
             ("FEM mean", val(c.get("nu_field_fem_mean"))),
             ("RMS error vs FEM", val(c.get("nu_field_error_rms"))),
             ("mean vs input", pct(rel(c.get("nu_field_mean"), run.nu)))]
    doc.table((f"Poisson field (per-sphere ν, input {val(run.nu)})", "value"), nrows)


def section_figures(doc, run):
    doc.heading(2, "Figures")
    made = []
    for fn in (figure_deformed, figure_poisson, figure_field_errors, figure_boundary_profiles,
               figure_displacement_profiles):
        fig = fn(run)
        if fig is not None:
            doc.figure(*fig)
            made.append(fig[0])
    if not made:
        fig = figure_packing(run)
        if fig is not None:
            doc.figure(*fig)
            made.append(fig[0])
        else:
            doc.note("No figure could be drawn for this run.")
    if run.dem and not run.dem_stable:
        doc.note("The DEM figures are skipped: the DEM is unstable.")
    for name in FIGURE_FILES:  # a figure from an earlier report that no longer applies
        p = os.path.join(run.path, name)
        if name not in made and os.path.exists(p):
            os.remove(p)
    return made


def section_missing(doc, run):
    items = list(dict.fromkeys(run.missing))
    if not run.fem:
        items.insert(0, ("FEM", "`fem` absent from summary.json"))
    if run.dem_stable and not run.cmp:
        items.insert(0, ("field comparison", "`compare` absent from summary.json"))
    if run.dem and not run.dem_stable:
        items.insert(0, ("DEM measurements and fields", "the DEM became unstable at step "
                         f"{run.dem.get('unstable_step', '?')}"))
    if not run.dem:
        items.insert(0, ("DEM", "`dem` absent from summary.json"))
    if not items:
        return
    doc.heading(2, "Not available in this run")
    doc.table(("what", "why"), items, numeric_from=99)


def section_reproduce(doc, run):
    doc.heading(2, "How to reproduce")
    rd = os.path.normpath(run.path)
    doc.code(f"build/demfem run {run.scene_file} --out {rd}\nbuild/demfem report {rd}")
    doc.para(f"Commit {run.commit}"
             + (f", {run.prov['compiler']}" if run.prov.get("compiler") else "")
             + (f", {run.prov['threads']} thread(s)" if run.prov.get("threads") else "")
             + (f", seed {run.prov['seed']}" if "seed" in run.prov else "")
             + f". This report: `/usr/bin/python3 reports/make_report.py {rd}`.")


# ----------------------------------------------------------------------------------------------
# The struck bar (load.kind = pulse, docs/waves.md)

def read_wave_histories(path):
    """dem_wave.h5 / fem_wave.h5 as a dict of arrays, or None where the file is absent."""
    if not os.path.exists(path):
        return None
    try:
        with h5py.File(path, "r") as f:
            return {k: f[k][:] for k in ("time", "stations/z", "stations/displacement",
                                          "stations/velocity", "energy/kinetic",
                                          "energy/elastic", "energy/boundary_work")}
    except (OSError, KeyError) as e:
        raise ReportError(f"{path}: {e}")


def dalembert(t, z, T, v_peak, c, L):
    """common/struck_bar.h's exact bar: the incident wave and its images."""
    def U(s):
        s = np.clip(s, 0, T)
        return v_peak * (0.5 * s - T / (4 * np.pi) * np.sin(2 * np.pi * s / T))
    u, sign, m = np.zeros_like(t), 1.0, 0
    while 2 * m * L + z < c * t.max():
        u += sign * (U(t - (2 * m * L + z) / c) + U(t - (2 * (m + 1) * L - z) / c))
        sign, m = -sign, m + 1
    return u


def figure_wave_histories(run, dem, fem):
    d = run.dem
    pulse = d["pulse"]
    exact = pulse["constraint"] == "one_dimensional"
    fig, ax = plt.subplots(figsize=(WIDTH_IN, 0.55 * WIDTH_IN))
    for k, z in enumerate(dem["stations/z"]):
        colour = f"C{k % 10}"
        ax.plot(1e3 * dem["time"], 1e6 * dem["stations/displacement"][k], color=colour, lw=1.2,
                label=f"DEM z = {z:.2f} m" if k == 0 else None)
        if fem is not None:
            ax.plot(1e3 * fem["time"], 1e6 * fem["stations/displacement"][k], "--",
                    color=colour, lw=1, label="FEM" if k == 0 else None)
        if exact:
            ax.plot(1e3 * dem["time"], 1e6 * dalembert(dem["time"], z, pulse["duration"],
                                                        pulse["peak_velocity"],
                                                        d["continuum_speed"], run.box[2]),
                    ":", color="k", lw=0.8, label="d'Alembert" if k == 0 else None)
    ax.set_xlabel("time, ms")
    ax.set_ylabel("displacement, µm")
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    save(fig, run, "wave_histories.png")
    return ("wave_histories.png", "station histories",
            "Displacement histories at the stations (the pulse's component; one colour a "
            "station, nearest the struck end first): DEM solid, FEM dashed"
            + (", d'Alembert dotted" if exact else "") + f". {run.caption_tail}")


def figure_wave_energy(run, dem):
    fig, ax = plt.subplots(figsize=(WIDTH_IN, 0.45 * WIDTH_IN))
    t = 1e3 * dem["time"]
    ax.plot(t, dem["energy/kinetic"], label="kinetic")
    ax.plot(t, dem["energy/elastic"], label="elastic")
    ax.plot(t, dem["energy/kinetic"] + dem["energy/elastic"], label="total", lw=1.5)
    ax.plot(t, dem["energy/boundary_work"], "--", color="k", lw=0.8, label="driver's work")
    ax.set_xlabel("time, ms")
    ax.set_ylabel("energy, J")
    ax.legend(fontsize=7)
    fig.tight_layout()
    save(fig, run, "wave_energy.png")
    return ("wave_energy.png", "DEM energy",
            "The DEM's energy: after the pulse the total of an undamped, conservative model "
            f"stays at the driver's work. {run.caption_tail}")


def wave_report(run):
    doc = Document()
    name = run.scene.get("name") or os.path.basename(os.path.normpath(run.path))
    doc.heading(1, f"Wave verification: {name}")
    if run.scene.get("description"):
        doc.para(run.scene["description"])
    d, f, c = run.dem or {}, run.fem or {}, run.cmp or {}
    if run.dem and not run.dem_stable:
        doc.warning(f"The DEM run became unstable at step {d.get('unstable_step', '?')} "
                    f"({d.get('instability', '')}): no wave speed is reported for it.")
    pulse = d.get("pulse", {})
    rows = [("scene file", f"`{run.scene_file}` (commit {run.commit})"),
            ("material", f"E = {val(run.E, 'Pa')}, ν = {val(run.nu)}, ρ = "
             f"{val(run.scene['material'].get('density', 2500), 'kg/m³')}"),
            ("bar", " × ".join(val(v) for v in run.box) + " m"),
            ("pulse", f"{pulse.get('direction', '—')}, {pulse.get('constraint', '—')}, "
             f"T = {val(pulse.get('duration'), 's')}, length c T = {val(pulse.get('length'), 'm')}"
             f" ({val(pulse.get('length_diameters'))} diameters)"),
            ("DEM", f"{d.get('law', '—')} law, {d.get('mass', '—')} mass (mass / ρV = "
             f"{val(d.get('mass_ratio'))}), {d.get('spheres', '—')} spheres, "
             f"{d.get('steps', '—')} steps, {val(d.get('wall_seconds'), 's')}")]
    if f:
        rows.append(("FEM", f"Q{f.get('degree', '?')}, {f.get('dofs', '—')} DoFs, "
                            f"{f.get('steps', '—')} steps, {val(f.get('wall_seconds'), 's')}"))
    doc.table(("run", ""), rows, numeric_from=99)
    doc.heading(2, "Wave speeds")
    cs = d.get("continuum_speed")
    speed_rows = [("continuum", val(cs, "m/s"), "", val(cs, "m/s"), "")]
    for label, m in [("DEM", d), ("FEM", f)]:
        if m and m.get("speed") is not None:
            speed_rows.append((label, val(m.get("speed"), "m/s"), pct(m.get("speed_error")),
                               val(m.get("speed_long_wave"), "m/s"),
                               pct(m.get("speed_long_wave_error"))))
    doc.table(("model", "front speed", "error", "long-wave speed", "error"), speed_rows)
    doc.para("Front: the fitted slope of the half-peak arrivals; long-wave: the same through the "
             "velocity centroids (docs/waves.md, \"Picking the arrivals\").")
    en = d.get("energy") or {}
    doc.heading(2, "Energy and signals")
    sig = [("DEM energy drift after the pulse", pct(en.get("drift_after_pulse"))),
           ("DEM total − work after the pulse, over the work", pct(en.get("balance_error")))]
    for key, label in [("displacement_l2_max", "DEM–FEM displacement L2 (worst station)"),
                       ("velocity_l2_max", "DEM–FEM velocity L2 (worst station)"),
                       ("dem_exact_displacement_l2_max", "DEM–d'Alembert displacement L2"),
                       ("fem_exact_displacement_l2_max", "FEM–d'Alembert displacement L2")]:
        if c.get(key) is not None:
            sig.append((label, f"{c[key]:.3g}"))
    doc.table(("figure", "value"), sig)
    doc.heading(2, "Figures")
    dem_h = read_wave_histories(os.path.join(run.path, "dem_wave.h5"))
    fem_h = read_wave_histories(os.path.join(run.path, "fem_wave.h5"))
    if dem_h is not None and run.dem_stable:
        doc.figure(*figure_wave_histories(run, dem_h, fem_h))
        doc.figure(*figure_wave_energy(run, dem_h))
    else:
        doc.note("No DEM station histories to plot (the DEM did not run or became unstable).")
    section_reproduce(doc, run)
    write_report(doc, run.path, "report", f"Wave verification: {name}")


# ----------------------------------------------------------------------------------------------

def main(argv):
    if len(argv) != 2:
        raise ReportError("usage: make_report.py RUN_DIR")
    run = Run(argv[1])
    if run.scene.get("load", {}).get("kind") == "pulse":
        return wave_report(run)
    doc = Document()
    doc.heading(1, f"UCS verification: {run.scene.get('name') or os.path.basename(os.path.normpath(run.path))}")
    section_verdict(doc, run)
    section_header(doc, run)
    section_macro(doc, run)
    section_compare(doc, run)
    section_figures(doc, run)
    section_missing(doc, run)
    section_reproduce(doc, run)
    write_report(doc, run.path, "report", f"UCS verification: {run.scene.get('name', '')}")

if __name__ == "__main__":
    run_report(main, "make_report")
