"""Figures laid out like the paper's (Whitehouse & Brown, Figs. 2-5) and the case histories,
drawn from saved results only, so ``encounter plot DIR`` redraws them without recomputing.

- Fig. 3: dCT/CT*, dbeta1c, dbeta1s against mu, levels 2 and 3 and the analytic model
  (Eqs. 8-11, components.analytic), one column per vortex sense;
- Fig. 4: the same for levels 0 and 1 (level 2 thin, for reference);
- Fig. 5: the long-period variability of CT/CT*, beta1c, beta1s, levels 0 and 1;
- Fig. 2: beta1c and beta1s of the trimmed isolated rotor against mu, one line per graph
  (W's wake, uniform inflow, dynamic inflow);
- history of every case: C_T, flapping and (a free vortex) the core displacement, the vortex
  introduction and the measurement window marked.

A point whose case did not settle is drawn open, one whose trim did not converge with a cross;
failed cases are left out and listed in the caption. Angles in degrees, mu on the x axis.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from orchestrator.store import atomic_path

LEVEL_STYLE = {0: ("tab:red", "o"), 1: ("tab:blue", "s"), 2: ("tab:green", "^"),
               3: ("tab:purple", "D")}
RESPONSE = [("dCT_over_CT", "ΔC_T / C_T*"), ("dbeta1c_deg", "Δβ1c (deg)"),
            ("dbeta1s_deg", "Δβ1s (deg)")]
VARIABILITY = [("var_CT_over_CT", "var C_T / C_T*"), ("var_beta1c_deg", "var β1c (deg)"),
               ("var_beta1s_deg", "var β1s (deg)")]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> Path:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    _plt().close(fig)
    return path


def _row_root(root: Path, r: dict) -> Path:
    """The sweep folder holding the row's case: its ``source_dir`` in a report combining
    several folders (report.write_merged_report), else root."""
    return Path(r["source_dir"]) if r.get("source_dir") else root


def _truthy(v) -> bool:
    return v is True or str(v).lower() == "true"


def analytic_lines(mu: np.ndarray, sense: str, vortex: dict | None = None) -> dict:
    """Eqs. 8-11 (components.analytic) along mu, in the summary's units (degrees)."""
    from components.analytic import eq8_11_perturbations, paper_moments
    from components.vortex.profiles import make_profile

    v = vortex or {}
    prof = make_profile(v.get("profile", "mccormick"), v.get("rc", 0.4484), v.get("vc", 0.0857))
    s = 1 if sense == "positive" else -1
    moments = paper_moments(prof, s)
    out = {k: [] for k, _ in RESPONSE}
    for m in mu:
        r = eq8_11_perturbations(prof, float(m), s, moments_cache=moments)
        out["dCT_over_CT"].append(r["dCT_over_CT"])
        out["dbeta1c_deg"].append(np.degrees(r["dbeta1c"]))
        out["dbeta1s_deg"].append(np.degrees(r["dbeta1s"]))
    return {k: np.array(v_) for k, v_ in out.items()}


def _level(r) -> int | None:
    try:
        return int(r.get("level"))
    except (TypeError, ValueError):
        return None


def _points(ax, rows, key, level, color, marker, label, lw=1.2):
    rs = sorted((r for r in rows if _level(r) == level and r.get("status") == "done"),
                key=lambda r: r["mu"])
    if not rs:
        return
    mu = np.array([r["mu"] for r in rs])
    y = np.array([r.get(key, np.nan) for r in rs], dtype=float)
    ax.plot(mu, y, "-", color=color, lw=lw, label=label)
    settled = np.array([_truthy(r.get("settled")) for r in rs])
    trimmed = np.array([_truthy(r.get("trim_converged", True)) for r in rs])
    ax.plot(mu[settled], y[settled], marker, color=color, ms=5, ls="none")
    ax.plot(mu[~settled], y[~settled], marker, color=color, ms=6, ls="none", mfc="none")
    if np.any(~trimmed):
        ax.plot(mu[~trimmed], y[~trimmed], "x", color="k", ms=8, ls="none")


def _legend_notes(fig, rows) -> None:
    failed = [r["name"] for r in rows if r.get("status") == "failed"]
    note = "filled: settled; open: not settled; x: trim not converged"
    if failed:
        note += f"; failed (not shown): {', '.join(failed[:6])}" + (" ..." if len(failed) > 6
                                                                    else "")
    fig.text(0.01, 0.005, note, fontsize=7)


def figure_response(path: Path, rows: list[dict], levels: tuple[int, ...], title: str,
                    quantities=RESPONSE, analytic: bool = True, vortex: dict | None = None,
                    reference_level: int | None = None) -> Path | None:
    """Figs. 3-5 layout: one row per quantity, one column per sense, one line per level."""
    senses = [s for s in ("positive", "negative") if any(r.get("sense") == s for r in rows)]
    if not senses or not any(_level(r) in levels for r in rows):
        return None
    plt = _plt()
    fig, axes = plt.subplots(len(quantities), len(senses), figsize=(5.2 * len(senses), 8.4),
                             sharex=True, squeeze=False)
    mus = [r["mu"] for r in rows if _level(r) in levels]
    grid = np.linspace(0.0, max(0.35, max(mus)), 36)
    for j, sense in enumerate(senses):
        rs = [r for r in rows if r.get("sense") == sense]
        ana = analytic_lines(grid, sense, vortex) if analytic else None
        for i, (key, label) in enumerate(quantities):
            ax = axes[i, j]
            for lv in levels:
                color, marker = LEVEL_STYLE[lv]
                _points(ax, rs, key, lv, color, marker, f"level {lv}")
            if reference_level is not None:
                _points(ax, rs, key, reference_level, "0.6", ".", f"level {reference_level}",
                        lw=0.8)
            if ana is not None and key in ana:
                ax.plot(grid, ana[key], "k--", lw=1.0, label="analytic (Eqs. 8-11)")
            ax.axhline(0.0, color="0.8", lw=0.6)
            ax.set_ylabel(label)
            if i == 0:
                ax.set_title(f"{sense} vortex", fontsize=10)
        axes[-1, j].set_xlabel("advance ratio μ")
    axes[0, 0].legend(fontsize=7, loc="best")
    fig.suptitle(title, fontsize=11)
    _legend_notes(fig, rows)
    fig.tight_layout(rect=(0, 0.02, 1, 0.97))
    return _save(fig, path)


def figure2(path: Path, rows: list[dict]) -> Path | None:
    """beta1c and beta1s of the trimmed isolated rotor (cyclic held fixed) against mu, one
    line per graph (wake model)."""
    rs = [r for r in rows if r.get("status") == "done" and "trim_beta1c_deg" in r
          and r.get("graph", "").startswith("isolated")]
    if not rs:
        return None
    plt = _plt()
    fig, axes = plt.subplots(2, 1, figsize=(6, 7), sharex=True)
    for g in sorted({r["graph"] for r in rs}):
        gr = sorted((r for r in rs if r["graph"] == g), key=lambda r: r["mu"])
        mu = [r["mu"] for r in gr]
        for ax, key in zip(axes, ("trim_beta1c_deg", "trim_beta1s_deg")):
            ax.plot(mu, [r[key] for r in gr], "o-", ms=4, label=g)
    axes[0].set_ylabel("β1c (deg)")
    axes[1].set_ylabel("β1s (deg)")
    axes[1].set_xlabel("advance ratio μ")
    axes[0].legend(fontsize=8)
    fig.suptitle("Fig. 2: flapping of the isolated rotor, cyclic held fixed", fontsize=11)
    fig.tight_layout()
    return _save(fig, path)


# -- histories ------------------------------------------------------------------------------------

def read_history(path: Path) -> dict[str, np.ndarray]:
    with open(path, newline="") as f:
        names = next(csv.reader(f))
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {n: data[:, i] for i, n in enumerate(names)}


def history_from_recorder(rec) -> dict[str, np.ndarray]:
    names, data = rec.columns()
    return {n: data[:, i] for i, n in enumerate(names)}


def plot_history_columns(path: Path, h: dict[str, np.ndarray], title: str, t_intro: float,
                         settle_revs: float, window_revs: float) -> Path:
    """C_T, flapping and (when it moves) the vortex core displacement against revolutions,
    the vortex introduction (dotted) and the measurement window (shaded) marked."""
    plt = _plt()
    revs = h["t"] / (2 * np.pi)
    core = sorted(k for k in h if k.startswith("core_"))
    disp = {k: h[k] - h[k][np.searchsorted(h["t"], t_intro)] for k in core} if core else {}
    moving = any(np.ptp(v) > 1e-9 for v in disp.values())
    fig, axes = plt.subplots(3 if moving else 2, 1, figsize=(8, 8.5 if moving else 6),
                             sharex=True)
    axes[0].plot(revs, h["CT"], lw=0.8)
    axes[0].set_ylabel("C_T")
    for name in ("beta0_deg", "beta1c_deg", "beta1s_deg"):
        axes[1].plot(revs, h[name], lw=0.8, label=name.replace("_deg", ""))
    axes[1].set_ylabel("flap (deg)")
    axes[1].legend(loc="best", fontsize=8)
    if moving:
        for k, v in disp.items():
            if np.ptp(v) > 1e-9:
                axes[2].plot(revs, v, lw=0.8, label=f"d{k[5:]}")
        axes[2].set_ylabel("vortex core displacement (R)")
        axes[2].legend(loc="best", fontsize=7, ncol=3)
    r0 = t_intro / (2 * np.pi)
    for ax in axes:
        ax.axvline(r0, color="k", ls=":", lw=0.8)
        ax.axvspan(r0 + settle_revs, r0 + settle_revs + window_revs, color="0.9", zorder=0)
    axes[0].text(r0 + settle_revs, axes[0].get_ylim()[1], " measurement window", va="top",
                 fontsize=7)
    axes[-1].set_xlabel("revolutions (dotted: vortex introduced)")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def plot_case_history(path: Path, rec, title: str, t_intro: float, settle_revs: float,
                      window_revs: float) -> Path:
    """history.png of a case from its recorder; ``settle_revs``: the settle the case ran (the
    summary's, longer than [time] settle_revs when it settled until stationary)."""
    return plot_history_columns(path, history_from_recorder(rec), title, t_intro, settle_revs,
                                window_revs)


def redraw_histories(root: Path) -> list[Path]:
    """history.png of every done case folder, from its history.csv and case.json."""
    import json

    out = []
    for d in sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith(".")):
        hist, meta = d / "history.csv", d / "case.json"
        if not (hist.is_file() and meta.is_file()):
            continue
        m = json.loads(meta.read_text())
        t = m["resolved"]["time"] if "resolved" in m else {}
        s = m.get("summary", {})
        out.append(plot_history_columns(d / "history.png", read_history(hist), d.name,
                                        m["t_intro"], s.get("settle_revs", t.get("settle_revs", 0)),
                                        t.get("window_revs", 0)))
    return out


def transverse_figure(path: Path, root: Path, rows: list[dict],
                      axis_x: float | None = None) -> Path | None:
    """The response during the passage of a vortex lying across the flight path: C_T/C_T*
    and the flapping of every case against revolutions since the vortex was introduced; with
    ``axis_x`` (where the axis was at the introduction) the times the free stream carries it
    over the disc's leading edge, the hub and the trailing edge are marked."""
    import json

    cases = [r for r in rows if r.get("status") == "done"]
    if not cases:
        return None
    plt = _plt()
    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    for r in cases:
        d = _case_folder(root, r)
        if not (d / "history.csv").is_file():
            continue
        h = read_history(d / "history.csv")
        m = json.loads((d / "case.json").read_text())
        revs = (h["t"] - m["t_intro"]) / (2 * np.pi)
        sel = revs >= 0
        ct0 = r.get("CT_trim") or 1.0
        axes[0].plot(revs[sel], h["CT"][sel] / ct0 - 1, lw=0.8, label=r["name"])
        for ax, k in zip(axes[1:], ("beta0_deg", "beta1c_deg", "beta1s_deg")):
            ax.plot(revs[sel], h[k][sel], lw=0.8)
    mus = {r["mu"] for r in cases}
    if axis_x is not None and len(mus) == 1 and min(mus) > 0:
        mu = mus.pop()
        for x, ls in ((1.0, "--"), (0.0, "-"), (-1.0, "--")):
            for ax in axes:
                ax.axvline((axis_x - x) / (mu * 2 * np.pi), color="0.5", ls=ls, lw=0.7)
        axes[-1].text((axis_x) / (mu * 2 * np.pi), axes[-1].get_ylim()[0], " over the hub",
                      fontsize=7, va="bottom")
    axes[0].set_ylabel("C_T / C_T,trim - 1")
    for ax, k in zip(axes[1:], ("β0", "β1c", "β1s")):
        ax.set_ylabel(f"{k} (deg)")
    axes[-1].set_xlabel("revolutions since the vortex was introduced")
    axes[0].legend(fontsize=7)
    fig.suptitle("Vortex across the flight path: response during the passage", fontsize=11)
    fig.tight_layout()
    return _save(fig, path)


# -- snapshots: ParaView collections and Fig. 6 ----------------------------------------------

_STEP_RE = r"_(\d+)\.vti$"


def write_pvd(folder: Path, dt: float, t0: float = 0.0) -> Path | None:
    """``<folder>.pvd``: the .vti snapshots of ``folder`` as one ParaView collection, each at
    time t0 + step * dt, step the number ending its name and t0 the time the component started
    counting (0 for W, which runs from the trim; the introduction for V), so the collections of
    one case share the simulation's time base and ParaView plays them together."""
    import re

    files = []
    for f in sorted(Path(folder).glob("*.vti")):
        m = re.search(_STEP_RE, f.name)
        if m:
            files.append((t0 + int(m.group(1)) * dt, f))
    if not files:
        return None
    lines = ['<?xml version="1.0"?>',
             '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
             "  <Collection>"]
    lines += [f'    <DataSet timestep="{t:.9g}" group="" part="0" '
              f'file="{Path(folder).name}/{f.name}"/>' for t, f in files]
    lines += ["  </Collection>", "</VTKFile>", ""]
    out = Path(folder).with_suffix(".pvd")
    from orchestrator.store import atomic_write_text

    atomic_write_text(out, "\n".join(lines))
    return out


#: a low contour of |omega| (Omega) for Fig. 6: the global wake geometry, not its fine detail
FIG6_CONTOUR = 0.1


def _render_surfaces(items, view: str, size=(520, 400)) -> np.ndarray:
    """Surfaces |omega| = level of the .vti files in ``items`` [(path, colour, level)], seen
    from the side (along +y) or from above (along -z), rendered off-screen; an RGB array."""
    import vtk
    from vtk.util import numpy_support

    ren = vtk.vtkRenderer()
    ren.SetBackground(1, 1, 1)
    for path, colour, level in items:
        reader = vtk.vtkXMLImageDataReader()
        reader.SetFileName(str(path))
        reader.Update()
        img = reader.GetOutput()
        pd = img.GetPointData()   # the snapshots hold point data at the cell centres
        w = numpy_support.vtk_to_numpy(pd.GetArray("omega"))
        mag = numpy_support.numpy_to_vtk(np.sqrt(np.sum(w.astype(float) ** 2, axis=1)),
                                         deep=True)
        mag.SetName("omega_abs")
        pd.AddArray(mag)
        pd.SetActiveScalars("omega_abs")
        contour = vtk.vtkContourFilter()
        contour.SetInputData(img)
        contour.SetValue(0, level)
        mapper = vtk.vtkPolyDataMapper()
        mapper.SetInputConnection(contour.GetOutputPort())
        mapper.ScalarVisibilityOff()
        actor = vtk.vtkActor()
        actor.SetMapper(mapper)
        actor.GetProperty().SetColor(*colour)
        actor.GetProperty().SetOpacity(0.85)
        ren.AddActor(actor)
    disc = vtk.vtkDiskSource()
    disc.SetInnerRadius(0.0)
    disc.SetOuterRadius(1.0)
    disc.SetCircumferentialResolution(60)
    dm = vtk.vtkPolyDataMapper()
    dm.SetInputConnection(disc.GetOutputPort())
    da = vtk.vtkActor()
    da.SetMapper(dm)
    da.GetProperty().SetColor(0.2, 0.2, 0.2)
    da.GetProperty().SetOpacity(0.35)
    ren.AddActor(da)
    cam = ren.GetActiveCamera()
    cam.SetFocalPoint(-0.5, 0, -0.5)
    if view == "side":
        cam.SetPosition(-0.5, -12.0, -0.5)
        cam.SetViewUp(0, 0, 1)
    else:
        cam.SetPosition(-0.5, 0, 12.0)
        cam.SetViewUp(1, 0, 0)
    cam.SetParallelProjection(True)
    cam.SetParallelScale(2.6)
    win = vtk.vtkRenderWindow()
    win.SetOffScreenRendering(1)
    win.AddRenderer(ren)
    win.SetSize(*size)
    win.Render()
    grab = vtk.vtkWindowToImageFilter()
    grab.SetInput(win)
    grab.Update()
    out = grab.GetOutput()
    nx, ny, _ = out.GetDimensions()
    arr = numpy_support.vtk_to_numpy(out.GetPointData().GetScalars()).reshape(ny, nx, -1)
    win.Finalize()
    return arr[::-1, :, :3]


def _case_folder(root: Path, r: dict) -> Path:
    root = _row_root(root, r)
    d = root / f"{r['name']}-{r['key']}"
    return d if d.is_dir() else root / r["name"]


def figure6(path: Path, root: Path, rows: list[dict], level: float = FIG6_CONTOUR) -> Path | None:
    """Fig. 6 layout: surfaces of constant |omega| (wake grey-blue, vortex red) at the end of
    each case, from the side and from above; one row per graph, columns per mu and view."""
    try:
        import vtk  # noqa: F401 - optional (a test dependency): without it there is no Fig. 6
    except ImportError:
        return None
    cases = []
    for r in rows:
        if r.get("status") != "done":
            continue
        d = _case_folder(root, r)
        w = sorted((d / "snapshots_W").glob("*.vti")) if (d / "snapshots_W").is_dir() else []
        if w:
            v = sorted((d / "snapshots_V").glob("*.vti")) if (d / "snapshots_V").is_dir() else []
            cases.append((r, w[-1], v[-1] if v else None))
    if not cases:
        return None
    graphs = list(dict.fromkeys(r["graph"] for r, _, _ in sorted(
        cases, key=lambda c: (c[0]["graph"] != "isolated_rotor", -(_level(c[0]) or 0)))))
    mus = sorted({r["mu"] for r, _, _ in cases})
    plt = _plt()
    fig, axes = plt.subplots(len(graphs), 2 * len(mus), figsize=(4.2 * 2 * len(mus),
                                                                 3.4 * len(graphs)),
                             squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for r, w, v in cases:
        i, j = graphs.index(r["graph"]), mus.index(r["mu"])
        items = [(w, (0.35, 0.5, 0.8), level)] + ([(v, (0.85, 0.2, 0.15), level)] if v else [])
        for k, view in enumerate(("side", "top")):
            ax = axes[i, 2 * j + k]
            ax.imshow(_render_surfaces(items, view))
            ax.set_title(f"{r['graph']}, μ = {r['mu']:g}, {view}", fontsize=9)
    fig.suptitle(f"Fig. 6: surfaces |ω| = {level:g} Ω of the rotor wake (blue) and the vortex "
                 f"(red) at the end of each case", fontsize=11)
    fig.tight_layout()
    return _save(fig, path)
