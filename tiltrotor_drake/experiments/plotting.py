"""Matplotlib figures in the style of the dissertation's Figures 9–20.

One figure per group of signals (positions with their reference, tracking errors,
attitude, rotor tilts and load angles, inputs with their bounds) with one line per run,
so that several controllers (or one controller under several plant cases) can be read
against each other; and the 3-D path with equally scaled axes (Figure 9 style). The runs are
drawn from the widest line to the narrowest, so that a run drawn over another leaves it visible
on both sides; the positions get a zoom inset where the runs depart most from their reference,
and the 3-D path magnifies the runs' departures from the reference (by a factor it names), since
both are centimetres on a 6 m circle.

Figures are made with pyplot, so that a notebook shows them inline, but this module
never chooses a backend (only command-line entry points may); :func:`save_run_figures`
closes the figures it writes.
"""

from __future__ import annotations

import pathlib
from collections.abc import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.font_manager import FontProperties

from tiltrotor_drake.experiments.figure_groups import (  # noqa: F401 — the groups belong to the figures' API
    DEFAULT_GROUPS,
    FIGURES,
    GROUPS,
    WINDOWS,
    figure_columns,
)
from tiltrotor_drake.experiments.metrics import InputBounds
from tiltrotor_drake.model.params import COORDINATE_NAMES, INPUT_NAMES

_SYMBOLS = {
    "x": "x", "y": "y", "z": "z", "phi": "φ", "theta": "θ", "psi": "ψ", "alpha_r": "α_r", "alpha_l": "α_l",
    "gamma_1": "γ₁", "gamma_2": "γ₂", "f_r": "f_r", "f_l": "f_l", "tau_r": "τ_r", "tau_l": "τ_l",
}
_UNITS = {**{c: "m" for c in ("x", "y", "z")}, **{c: "rad" for c in COORDINATE_NAMES[3:]},
          "f_r": "N", "f_l": "N", "tau_r": "N·m", "tau_l": "N·m"}
_LABELS = {k: f"{_SYMBOLS[k]} [{_UNITS[k]}]" for k in _SYMBOLS}

#: Fixed colours so that a controller keeps its colour across figures.
COLORS: dict[str, str] = {
    "LQR (Riccati)": "tab:gray", "LQR": "tab:gray", "LQR (Appendix A.2)": "black",
    "I-SSMPC": "tab:blue", "NI-SSMPC": "tab:red",
    "nominal": "black", "+30 %": "tab:orange", "−30 %": "tab:green",
}
_CYCLE = ("tab:blue", "tab:red", "tab:green", "tab:orange", "tab:purple", "tab:brown", "tab:pink", "tab:olive")


def _colors(labels: Sequence[str]) -> dict[str, str]:
    spare = iter(c for c in _CYCLE if c not in {COLORS.get(label) for label in labels})
    return {label: COLORS.get(label) or next(spare, None) for label in labels}


def disturbance_times(frame: pd.DataFrame) -> list[float]:
    """Times [s] at which the logged generalized disturbance ``F_*`` changes (the Table 4 steps)."""
    cols = [f"F_{c}" for c in COORDINATE_NAMES if f"F_{c}" in frame]
    if not cols or len(frame) < 2:
        return []
    F = frame[cols].to_numpy()
    changed = np.any(np.abs(np.diff(F, axis=0)) > 1e-12, axis=1)
    return [float(t) for t in frame["time"].to_numpy()[1:][changed]]


#: The label of the line that marks the times at which the disturbance changes (in the legend).
_STEPS = "disturbance changes (steps, gust edges)"


def _widths(n: int) -> np.ndarray:
    """Line widths of ``n`` runs in drawing order: from wide to narrow, so that each run drawn over the
    previous ones leaves them visible on both sides."""
    return np.linspace(2.8, 0.8, n) if n > 1 else np.array([0.9])


def _grid(n: int) -> tuple[int, int]:
    return (n, 1) if n <= 3 else ((n + 1) // 2, 2)


#: Blank figures of :func:`plot_signals` that :func:`save_run_figures` has written and emptied, by layout
#: (rows, columns, panels): its next figure of that layout is drawn into one if the rcParams it was made under
#: (``_tiltrotor_rc``) are still the same (:func:`_blank_panels`).
_BLANK: dict[tuple[int, int, int], Figure] = {}


def _blank_panels(rows: int, cols: int, n: int, reuse: bool) -> tuple[Figure, np.ndarray]:
    """A figure with a ``rows`` × ``cols`` grid of panels sharing x: a kept blank one when ``reuse``, else new.

    A new figure costs a third of a figure's time before anything is plotted: its panels, and then the first
    draw makes every tick (a Line2D and a Text each); a kept one has them (:func:`_empty`)."""
    kept = _BLANK.pop((rows, cols, n), None) if reuse else None
    fig = kept if kept is not None and kept._tiltrotor_rc == dict(plt.rcParams) else None  # a new style: new ticks
    if fig is None:
        fig = plt.figure(figsize=(10, 1.9 * rows + 1.3) if cols == 2 else (8.5, 2.0 * rows + 1.3))
        fig.subplots(rows, cols, sharex=True, squeeze=False)
        fig._tiltrotor_rc = dict(plt.rcParams)  # what its ticks were made under
    return fig, np.asarray(fig.axes, dtype=object)


def _empty(fig: Figure, n: int) -> None:
    """Put ``fig`` (of :func:`plot_signals`, ``n`` panels, saved and closed) back to what :func:`_blank_panels`
    makes, for the next figure of its layout: no lines or legend, limits autoscaled from new data, the panels
    where a new figure has them. A figure of one layout labels and hides the same panels every time, and
    :func:`save_run_figures` always sets a title (``suptitle`` replaces the text of the last one)."""
    rows, cols = _grid(n)
    for ax in fig.axes:
        for inset in list(ax.child_axes):  # the zoom insets of the positions
            inset.remove()
        for artist in (*ax.lines, *ax.texts, *ax.patches, *ax.collections):
            artist.remove()
        ax.set_prop_cycle(None)  # the colours of runs beyond the fixed ones
        ax.relim()
        ax.set_autoscale_on(True)  # a zoom window turned it off
    for legend in list(fig.legends):
        legend.remove()
    # A new figure's panel positions: an axhline's or axvline's data limits pass through them (to the last bit).
    fig.subplots_adjust(**{k: plt.rcParams[f"figure.subplot.{k}"] for k in ("left", "right", "bottom", "top",
                                                                            "wspace", "hspace")})
    FigureCanvasAgg(fig)  # closing left a bare canvas, which cannot measure text for _fixed_layout
    _BLANK[(rows, cols, n)] = fig


def plot_signals(runs: Mapping[str, pd.DataFrame], signals: Sequence[str], title: str = "", reference: bool = True,
                 kind: str = "value", settled: pd.DataFrame | None = None, bounds: InputBounds | None = None,
                 window: tuple[float, float] | None = None) -> Figure:
    """One panel per signal, one line per run.

    ``kind``: ``value`` (the signal, its reference dashed from the first run when
    ``reference``), ``tracked`` (a value, with a zoom inset around the time where a run
    departs most from its reference), ``error`` (signal − reference) or ``input`` (the
    applied input and the actuator ``bounds`` drawn). ``settled``: optional frame (``time`` and signal
    columns) drawn dotted, e.g. the static equilibrium under the applied disturbance.
    Thin vertical lines mark the times at which the disturbance changes. ``window``:
    (start, end) [s] to zoom into, the y axes scaled to the data inside it.
    """
    return _plot_signals(runs, signals, title, reference, kind, settled, bounds, window, reuse=False)


def _plot_signals(runs, signals, title, reference, kind, settled, bounds, window, reuse: bool) -> Figure:
    """:func:`plot_signals`, drawn into a kept blank figure of its layout when ``reuse`` (:func:`_blank_panels`)."""
    if kind not in ("value", "tracked", "error", "input"):
        raise ValueError(f"kind must be 'value', 'tracked', 'error' or 'input', got {kind!r}")
    if not runs:
        raise ValueError("runs must hold at least one run")
    rows, cols = _grid(len(signals))
    fig, axes = _blank_panels(rows, cols, len(signals), reuse)
    colors = _colors(list(runs))
    first = next(iter(runs.values()))
    steps = disturbance_times(first)
    limits = (bounds or InputBounds()).lower(), (bounds or InputBounds()).upper()
    for ax, name in zip(axes, signals):
        if steps:
            _draw_steps(ax, steps)
        if kind in ("value", "tracked") and reference and f"{name}_ref" in first:
            ax.plot(first["time"], first[f"{name}_ref"], color="black", ls="--", lw=0.9, label="reference",
                    zorder=3)
        if settled is not None and name in settled:
            ax.plot(settled["time"], settled[name], color="tab:purple", ls=(0, (1, 1.2)), lw=2.0, zorder=5,
                    label="static equilibrium under the disturbance")
        _draw_runs(ax, name, runs, colors, kind, limits)
    if window is not None:
        _zoom(axes[: len(signals)], window)
    if kind == "tracked":
        for ax, name in zip(axes, signals):
            _inset(ax, name, runs, colors)
    _hide_spare_and_label_bottom(axes, len(signals), cols)
    legend_rows = _legend_and_title(fig, axes[: len(signals)], title)
    _fixed_layout(fig, axes, rows, cols, top=0.62 + 0.16 * legend_rows)
    return fig


def _hide_spare_and_label_bottom(axes, n: int, cols: int) -> None:
    """Hide the panels beyond the ``n`` used ones; give the bottom panel of each column its time axis."""
    for ax in axes[n:]:
        ax.set_visible(False)
    for ax in axes[n - cols: n]:
        ax.set_xlabel("time [s]")
        ax.xaxis.set_tick_params(labelbottom=True)


def _draw_steps(ax, steps: list[float]) -> None:
    """Mark the disturbance ``steps`` [s] with one line of vertical segments (as many axvlines draw, at a
    fortieth of their cost)."""
    x = np.repeat(np.asarray(steps, dtype=float), 3)
    x[2::3] = np.nan
    y = np.tile([0.0, 1.0, np.nan], len(steps))
    ax.plot(x, y, color="0.85", lw=0.7, zorder=0, transform=ax.get_xaxis_transform(), scalex=True, scaley=False,
            label=_STEPS)


def _draw_runs(ax, name: str, runs, colors: dict[str, str], kind: str, limits) -> None:
    """One line per run of signal ``name`` (or of its error), the actuator bounds (``limits``: lower, upper) of
    an input, and the panel's y label and grid."""
    for (label, frame), width in zip(runs.items(), _widths(len(runs))):
        y = frame[name] - frame[f"{name}_ref"] if kind == "error" else frame[name]
        ax.plot(frame["time"], y, lw=width, color=colors[label], label=label)
    if kind == "input":
        i = list(INPUT_NAMES).index(name)
        for j, v in enumerate((limits[0][i], limits[1][i])):
            ax.axhline(v, color="tab:red", ls="-.", lw=0.9, label="actuator bounds" if j == 0 else None)
    if kind == "error":
        ax.axhline(0.0, color="black", lw=0.6)
        ax.set_ylabel(f"{_SYMBOLS.get(name, name)} − {_SYMBOLS.get(name, name)}_ref [{_UNITS.get(name, '')}]")
    else:
        ax.set_ylabel(_LABELS.get(name, name))
    ax.grid(True, alpha=0.3)


#: Size of a zoom inset (fractions of its panel's width and height) and its margin from the panel's edges.
_INSET_W, _INSET_H, _INSET_MARGIN = 0.24, 0.44, 0.03


def _inset(ax, name: str, runs, colors: dict[str, str]) -> None:
    """A zoom inset on ``ax``: ``name`` and its reference over a few seconds around the sample where a run
    departs most from the reference, in the corner of the panel that the runs' lines cross least (none when
    no run departs from it)."""
    if f"{name}_ref" not in next(iter(runs.values())):
        return
    peaks = [(float(np.nanmax(np.abs(d))), float(f["time"].to_numpy()[np.nanargmax(np.abs(d))]))
             for f in runs.values() if len(d := f[name].to_numpy() - f[f"{name}_ref"].to_numpy())
             and np.isfinite(d).any()]
    if not peaks or max(peaks)[0] <= 0.0:
        return
    t_peak = max(peaks)[1]
    times = np.concatenate([f["time"].to_numpy() for f in runs.values()])
    half = 0.02 * float(times.max() - times.min()) or 1.0
    inset = ax.inset_axes(_inset_corner(ax), zorder=6)
    first = next(iter(runs.values()))
    inset.plot(first["time"], first[f"{name}_ref"], color="black", ls="--", lw=0.9, zorder=3)
    for (label, frame), width in zip(runs.items(), _widths(len(runs))):
        inset.plot(frame["time"], frame[name], lw=width, color=colors[label])
    _zoom([inset], (t_peak - half, t_peak + half))
    inset.tick_params(labelsize=6, length=2, pad=1)
    inset.grid(True, alpha=0.3)
    inset.set_title(f"t = {t_peak - half:.3g}–{t_peak + half:.3g} s", fontsize=6, pad=2)


def _inset_corner(ax) -> list[float]:
    """[x, y, width, height] (fractions of ``ax``) of the corner box the lines drawn on ``ax`` cross least."""
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()  # autoscales now, as drawing would
    points = [np.column_stack([line.get_xdata(), line.get_ydata()]) for line in ax.get_lines()
              if line.get_label() != _STEPS and len(line.get_xdata()) > 2]
    xy = np.concatenate(points) if points else np.zeros((0, 2))
    u, v = (xy[:, 0] - x0) / ((x1 - x0) or 1.0), (xy[:, 1] - y0) / ((y1 - y0) or 1.0)
    w, h, m = _INSET_W, _INSET_H, _INSET_MARGIN
    corners = [[1 - m - w, 1 - m - h], [1 - m - w, m], [m, m], [m, 1 - m - h]]  # upper and lower right, then left
    crossed = [int(np.count_nonzero((u >= a - m) & (u <= a + w + m) & (v >= b - m) & (v <= b + h + m)))
               for a, b in corners]
    a, b = corners[int(np.argmin(crossed))]
    return [a, b, w, h]


def _zoom(axes, window: tuple[float, float]) -> None:
    """Limit the x axes of ``axes`` to ``window`` (start, end) [s] and scale each y axis to the data inside it."""
    t0, t1 = window
    if not t0 < t1:
        raise ValueError(f"window must be (start, end) with start < end, got {window!r}")
    for ax in axes:
        ax.set_xlim(t0, t1)
        ys = [line.get_ydata()[(line.get_xdata() >= t0) & (line.get_xdata() <= t1)] for line in ax.get_lines()
              if len(line.get_xdata()) > 2 and line.get_label() != _STEPS]
        ys = np.concatenate([y for y in ys if len(y)]) if any(len(y) for y in ys) else np.zeros(1)
        lo, hi = float(ys.min()), float(ys.max())
        pad = 0.08 * (hi - lo) if hi > lo else 0.05 * max(abs(hi), 1.0)
        ax.set_ylim(lo - pad, hi + pad)


def _legend_and_title(fig: Figure, axes, title: str) -> int:
    """One legend above the panels (each label once) and the ``title`` above it; return the legend's rows."""
    handles, labels = [], []
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    height = fig.get_figheight()  # place title and legend in inches from the top, whatever the figure's height
    ncol = len(labels) if len(labels) <= 5 else 3
    fig.legend(handles, labels, loc="upper center", ncol=ncol, fontsize=8, frameon=False,
               bbox_to_anchor=(0.5, 1 - 0.32 / height))
    if title:
        fig.suptitle(title, fontsize=11, y=1 - 0.04 / height)
    return -(-len(labels) // ncol)


#: Margins and gaps of :func:`plot_signals`' panels [in] besides the y tick labels (measured, see
#: :func:`_fixed_layout`): the right edge, the x label and ticks below, an offset text ("1e−5") above each panel.
_RIGHT_IN, _BOTTOM_IN, _HGAP_IN = 0.2, 0.6, 0.3


def _ytick_label_width(fig: Figure, ax, renderer) -> float:
    """Width [in] of the widest y tick label ``ax`` will draw, from its locator and formatter (no Tick objects)."""
    axis = ax.yaxis
    lo, hi = sorted(ax.get_ylim())  # autoscales now, as drawing would
    locs = [v for v in axis.get_major_locator()() if lo - 1e-9 * abs(hi - lo) <= v <= hi + 1e-9 * abs(hi - lo)]
    labels = axis.get_major_formatter().format_ticks(locs) if locs else []
    font = FontProperties(size=plt.rcParams["ytick.labelsize"])
    if renderer is None:  # a canvas that cannot measure text: 0.62 em per character
        return max((len(t) for t in labels), default=0) * 0.62 * font.get_size_in_points() / 72
    return max((renderer.get_text_width_height_descent(t, font, ismath=False)[0] for t in labels), default=0.0) / fig.dpi


def _fixed_layout(fig: Figure, axes, rows: int, cols: int, top: float) -> None:
    """Place the panels with margins in inches (``top``: the room for the title and the legend).

    ``tight_layout`` measured every artist to find them and cost a third of each figure's time (it lays
    every tick out once more before the figure is drawn). Here only the y tick labels are measured (their
    text, from each panel's locator and formatter); the room for the y label, the ticks and the x labels
    is fixed from the rc font sizes."""
    try:
        renderer = fig.canvas.get_renderer()
    except AttributeError:
        renderer = None
    rc = plt.rcParams
    points = (rc["ytick.major.size"] + rc["ytick.major.pad"] + rc["axes.labelpad"]) / 72
    label = 1.25 * FontProperties(size=rc["axes.labelsize"]).get_size_in_points() / 72  # the rotated y label
    width, height = fig.get_size_inches()
    bottom, top = _BOTTOM_IN / height, 1 - top / height
    axes_h = (height * (top - bottom) - (rows - 1) * _HGAP_IN) / rows
    fig.subplots_adjust(bottom=bottom, top=top, hspace=_HGAP_IN / axes_h)  # first: the y ticks depend on the height
    need = [0.0] * cols
    for k, ax in enumerate(axes):
        if ax.get_visible():
            need[k % cols] = max(need[k % cols], _ytick_label_width(fig, ax, renderer))
    need = [w + points + label + 0.1 for w in need]
    left, right = need[0] / width, 1 - _RIGHT_IN / width
    wgap = need[1] + 0.15 if cols > 1 else 0.0
    axes_w = (width * (right - left) - (cols - 1) * wgap) / cols
    fig.subplots_adjust(left=left, right=right, wspace=wgap / axes_w)


#: The factors :func:`plot_path_3d` may magnify the runs' departures from the reference by.
_MAGNIFICATIONS = (1, 2, 5, 10, 20, 50, 100, 200, 500, 1000)


def path_magnification(runs: Mapping[str, pd.DataFrame], share: float = 0.04, quantile: float = 0.9) -> int:
    """The largest factor of :data:`_MAGNIFICATIONS` that keeps a run's usual departure from its reference
    position (the ``quantile`` of its distance over the run: the disturbance steps' peaks are a few samples),
    magnified, within ``share`` of the reference path's largest extent (1 when a run has no reference or none
    departs from it)."""
    cols, refs = ["x", "y", "z"], ["x_ref", "y_ref", "z_ref"]
    if not all(c in f for f in runs.values() for c in refs):
        return 1
    first = next(iter(runs.values()))
    extent = float(np.ptp(first[refs].to_numpy(), axis=0).max()) if len(first) else 0.0
    distances = [np.linalg.norm(f[cols].to_numpy() - f[refs].to_numpy(), axis=1) for f in runs.values()]
    worst = max((float(np.nanquantile(d, quantile)) for d in distances if np.isfinite(d).any()), default=0.0)
    if not worst > 0.0 or not extent > 0.0:
        return 1
    return max(k for k in _MAGNIFICATIONS if k == 1 or k * worst <= share * extent)


def plot_path_3d(runs: Mapping[str, pd.DataFrame], title: str = "", magnify: int | None = None) -> Figure:
    """The flown paths and the reference in 3-D (Figure 9 style), axes equally scaled [m].

    ``magnify``: each run is drawn as reference + ``magnify`` × (run − reference), so that departures of
    centimetres from a path of metres show; None chooses it (:func:`path_magnification`), 1 draws the runs
    as flown. A factor above 1 is said in the legend."""
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    first = next(iter(runs.values()))
    ax.plot(first["x_ref"], first["y_ref"], first["z_ref"], color="black", ls="--", lw=0.9, label="reference")
    colors = _colors(list(runs))
    k = path_magnification(runs) if magnify is None else int(magnify)
    drawn = {}
    for (label, frame), width in zip(runs.items(), _widths(len(runs))):
        xyz = frame[["x", "y", "z"]].to_numpy()
        if k != 1:
            ref = frame[["x_ref", "y_ref", "z_ref"]].to_numpy()
            xyz = ref + k * (xyz - ref)
        drawn[label] = xyz
        ax.plot(xyz[:, 0], xyz[:, 1], xyz[:, 2], lw=width, color=colors[label], label=label)
    if k != 1:
        ax.plot([], [], [], color="none", label=f"(runs: departures from the reference ×{k})")
    pts = np.concatenate([*drawn.values(), first[["x_ref", "y_ref", "z_ref"]].to_numpy()])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    mid, half = (lo + hi) / 2, max(float((hi - lo).max()) / 2, 1e-3) * 1.05
    span = np.maximum(hi - lo, 1e-3) * 1.05
    for setter, m, s in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), mid, span):
        setter(m - s / 2, m + s / 2)
    ax.set_box_aspect(tuple(span / (2 * half)))  # equal metres per unit length on the three axes
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(fontsize=8, loc="upper left")
    if title:
        ax.set_title(title, fontsize=11)
    fig.tight_layout()
    return fig


def save_run_figures(runs: Mapping[str, pd.DataFrame], out_dir: str | pathlib.Path, prefix: str = "",
                     title: str = "", groups: Sequence[str] | None = None, settled: pd.DataFrame | None = None,
                     bounds: InputBounds | None = None, path3d: bool = True) -> list[pathlib.Path]:
    """Write one PNG per group of :data:`GROUPS` (:data:`DEFAULT_GROUPS` when ``groups`` is None; ``()``: none)
    and the 3-D path (``path3d``); return their paths.

    ``title`` starts every figure's title (e.g. "Nominal case"); ``prefix`` starts the file names.
    """
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    head = title or prefix.replace("_", " ")
    paths = []
    for name in DEFAULT_GROUPS if groups is None else groups:
        if name not in GROUPS:
            raise ValueError(f"groups: unknown figure group {name!r} (one of {', '.join(GROUPS)})")
        words, signals, kind = GROUPS[name]
        fig = _plot_signals(runs, signals, f"{head}: {words}" if head else words[0].upper() + words[1:], True, kind,
                            settled, bounds, WINDOWS.get(name), reuse=True)
        path = out_dir / f"{prefix + '_' if prefix else ''}{name}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        _empty(fig, len(signals))  # the next figure of this layout is drawn into it
        paths.append(path)
    if path3d:
        fig = plot_path_3d(runs, title=f"{head}: 3-D path (axes equally scaled)" if head else "3-D path")
        path = out_dir / f"{prefix + '_' if prefix else ''}path3d.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths
