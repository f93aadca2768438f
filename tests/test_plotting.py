"""Figures: one line per run, references, bounds and disturbance times drawn, equal-scaled 3-D path."""

import numpy as np
import pandas as pd
import pytest

from tiltrotor_drake.experiments import plotting
from tiltrotor_drake.model.params import COORDINATE_NAMES, INPUT_NAMES


def _frame(offset: float = 0.0, n: int = 200) -> pd.DataFrame:
    t = np.linspace(0.0, 10.0, n)
    data = {"time": t, "x": 3 * np.cos(t / 5) + offset, "y": 3 * np.sin(t / 5), "z": 1 + 0.2 * t}
    data.update({c: 0.01 * np.sin(t + k) for k, c in enumerate(COORDINATE_NAMES[3:])})
    data.update({f"{c}_ref": data[c] * 0 + (data[c] if c in ("y", "z") else 0.0) for c in COORDINATE_NAMES})
    data["x_ref"] = 3 * np.cos(t / 5)
    data.update({u: 10.0 + np.sin(t) for u in INPUT_NAMES})
    data.update({f"F_{c}": np.where(t >= 4.0, 1.0, 0.0) if c == "x" else np.zeros(n) for c in COORDINATE_NAMES})
    return pd.DataFrame(data)


def _horizontal(line) -> bool:
    y = np.asarray(line.get_ydata(), dtype=float)
    return len(y) == 2 and y[0] == y[1]


def test_one_line_per_run_with_reference_errors_and_bounds():
    runs = {"LQR (Appendix A.2)": _frame(0.1), "I-SSMPC": _frame(0.0)}
    fig = plotting.plot_signals(runs, ("x", "y"), title="t", kind="value")
    ax = fig.axes[0]
    labels = [line.get_label() for line in ax.get_lines()]
    assert labels.count("reference") == 1 and "LQR (Appendix A.2)" in labels and "I-SSMPC" in labels
    (steps,) = [line for line in ax.get_lines() if line.get_label() == plotting._STEPS]  # the disturbance step
    np.testing.assert_allclose(steps.get_xdata()[:2], 4.0, atol=0.06)  # a vertical segment at t = 4 s, bottom
    assert list(steps.get_ydata()[:2]) == [0.0, 1.0] and steps.get_transform() == ax.get_xaxis_transform()  # to top
    err = plotting.plot_signals(runs, ("x",), kind="error").axes[0]
    a2 = next(line for line in err.get_lines() if line.get_label() == "LQR (Appendix A.2)")
    np.testing.assert_allclose(a2.get_ydata(), 0.1)  # x − x_ref of the run offset by 0.1 m
    inputs = plotting.plot_signals(runs, INPUT_NAMES, kind="input").axes
    levels = {float(line.get_ydata()[0]) for line in inputs[0].get_lines() if _horizontal(line)}
    assert levels == {0.0, 17.0}  # thrust bounds [N]
    levels = {float(line.get_ydata()[0]) for line in inputs[2].get_lines() if _horizontal(line)}
    assert levels == {-2.0, 2.0}  # servo torque bounds [N·m]
    with pytest.raises(ValueError, match="kind"):
        plotting.plot_signals(runs, ("x",), kind="bars")


@pytest.mark.parametrize("window", [(2.0, 3.0), (3.0, 5.0)])  # the second holds the disturbance step at 4 s
def test_zoom_window_scales_to_the_data_inside(window):
    runs = {"a": _frame()}
    ax = plotting.plot_signals(runs, ("f_r",), window=window).axes[0]
    assert ax.get_xlim() == window
    t = np.linspace(0.0, 10.0, 200)
    inside = 10.0 + np.sin(t)[(t >= window[0]) & (t <= window[1])]
    lo, hi = ax.get_ylim()
    assert lo <= inside.min() and hi >= inside.max() and hi - lo < 1.5 * (inside.max() - inside.min()) + 1e-9


def test_path_3d_axes_are_equally_scaled():
    ax = plotting.plot_path_3d({"a": _frame()}).axes[0]
    spans = np.array([np.ptp(ax.get_xlim()), np.ptp(ax.get_ylim()), np.ptp(ax.get_zlim())])
    aspect = np.array(ax.get_box_aspect())
    np.testing.assert_allclose(aspect / aspect.max(), spans / spans.max(), rtol=1e-6)  # metres per unit length equal


def test_save_run_figures_writes_the_groups(tmp_path):
    paths = plotting.save_run_figures({"a": _frame(), "b": _frame(0.05)}, tmp_path, prefix="p", title="Case")
    assert sorted(p.name for p in paths) == sorted([f"p_{g}.png" for g in plotting.DEFAULT_GROUPS] + ["p_path3d.png"])
    with pytest.raises(ValueError, match="groups"):
        plotting.save_run_figures({"a": _frame()}, tmp_path, groups=("nope",))


@pytest.mark.parametrize("signals, kind", [(("x", "y", "z", "psi"), "error"), (("phi", "theta", "psi"), "value"),
                                           (("x",), "value"), (INPUT_NAMES, "input")])
def test_fixed_layout_keeps_every_label_inside_the_figure_and_off_the_other_panels(signals, kind):
    """The margins are fixed (no tight_layout): with wide tick labels (−0.00012…, an offset text on 1234.5 m)
    and two legend rows, no panel's labels leave the figure or reach another panel, the legend or the title."""
    import matplotlib.pyplot as plt

    wide = _frame()
    for c in COORDINATE_NAMES[3:]:
        wide[c] = -0.00012 + 1e-5 * np.sin(wide["time"])
    wide["x"] = 1234.5 + 0.01 * np.sin(wide["time"])
    runs = {name: wide for name in ("LQR (Appendix A.2)", "LQR (Riccati)", "I-SSMPC", "NI-SSMPC")}
    settled = wide[["time", *[c for c in signals if c in wide]]]
    fig = plotting.plot_signals(runs, signals, title="a title as long as the protocol's titles are", kind=kind,
                                settled=settled)
    renderer = fig.canvas.get_renderer()
    fig.draw(renderer)
    width, height = fig.bbox.width, fig.bbox.height
    panels = [ax for ax in fig.axes if ax.get_visible()]
    boxes = [ax.get_tightbbox(renderer) for ax in panels]
    for ax, box in zip(panels, boxes):
        assert box.x0 >= 0 and box.y0 >= 0 and box.x1 <= width and box.y1 <= height, (ax.get_ylabel(), box)
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            assert not boxes[i].overlaps(boxes[j]), (panels[i].get_ylabel(), panels[j].get_ylabel())
    for text in (fig.legends[0], fig._suptitle):
        box = text.get_window_extent(renderer)
        assert box.y1 <= height and box.x0 >= 0 and box.x1 <= width
        assert not any(box.overlaps(b) for b in boxes), text
    plt.close(fig)


@pytest.mark.parametrize("group", [*plotting.GROUPS, "path3d"])
def test_figure_columns_are_all_a_figure_reads(group):
    """A figure drawn from only figure_columns(group) (what the protocol reads from each saved run) has the
    same lines as one drawn from the whole frames."""
    import matplotlib.pyplot as plt

    full = {"A": _frame(0.1), "B": _frame(0.0)}
    wide = {k: f.assign(extra=1.0) for k, f in full.items()}
    cut = {k: f[[c for c in f.columns if c in plotting.figure_columns(group)]] for k, f in wide.items()}
    assert all("extra" not in f for f in cut.values())

    def lines(runs):
        if group == "path3d":
            fig = plotting.plot_path_3d(runs)
            data = [np.asarray(line.get_data_3d()) for ax in fig.axes for line in ax.get_lines()]
        else:
            words, signals, kind = plotting.GROUPS[group]
            fig = plotting.plot_signals(runs, signals, kind=kind, window=plotting.WINDOWS.get(group))
            data = [np.asarray(line.get_xydata()) for ax in fig.axes for line in ax.get_lines()]
        plt.close(fig)
        return data

    a, b = lines(wide), lines(cut)
    assert len(a) == len(b) and all(np.array_equal(x, y, equal_nan=True) for x, y in zip(a, b))


def _varied_runs():
    """Figure inputs that differ in every way a kept figure must forget: data ranges (tick counts, an offset
    text), the number of runs (legend rows), a settled curve, a zoom window's limits."""
    big = _frame(0.0).assign(x=lambda f: 1234.5 + 0.01 * np.sin(f["time"]), f_r=lambda f: 15.0 + 2 * np.sin(f["time"]))
    return [({"a": _frame(0.1), "b": _frame()}, "Case one", None),
            ({"LQR (Appendix A.2)": big, "LQR (Riccati)": _frame(), "I-SSMPC": big, "NI-SSMPC": _frame(3.0)},
             "a title as long as the protocol's titles are", big[["time", "x", "phi", "f_r"]]),
            ({"only": _frame(-2.0, n=50)}, "", None),
            ({f"run {k}": _frame(0.1 * k) for k in range(11)}, "beyond the fixed colours", None),
            ({f"run {k}": _frame(0.1 * k) for k in range(10)}, "and again", None)]


def _png_difference(a, b):
    """None when the files ``a`` and ``b`` hold the same bytes, else where they first differ. (Not ``assert
    a.read_bytes() == b.read_bytes()``: on a CI machine, where the environment sets CI, pytest explains a failed
    comparison of two byte strings by a full difflib diff of their reprs, which takes minutes for a PNG.)"""
    x, y = a.read_bytes(), b.read_bytes()
    if x == y:
        return None
    at = next((i for i, (p, q) in enumerate(zip(x, y)) if p != q), min(len(x), len(y)))
    return f"{a.parent.name}/{a.name} ({len(x)} bytes) and {b.parent.name}/{b.name} ({len(y)} bytes) first differ at byte {at}"


def test_a_kept_figure_draws_the_same_png_as_a_new_one(tmp_path, monkeypatch):
    """save_run_figures draws each figure into the emptied figure of the same layout it wrote before: the PNGs
    equal, byte for byte, those of new figures, whatever the previous figure held (and its zoom window)."""
    groups = ("tracking_errors", "positions", "inputs_detail", "attitude", "inputs")
    monkeypatch.setattr(plotting, "_BLANK", {})
    kept = [plotting.save_run_figures(runs, tmp_path / f"kept{i}", title=title, settled=settled, groups=groups,
                                      path3d=False) for i, (runs, title, settled) in enumerate(_varied_runs())]
    assert plotting._BLANK  # the layouts were kept for the next call
    for i, (runs, title, settled) in enumerate(_varied_runs()):
        plotting._BLANK.clear()  # every figure new
        new = plotting.save_run_figures(runs, tmp_path / f"new{i}", title=title, settled=settled, groups=groups,
                                        path3d=False)
        for a, b in zip(kept[i], new):
            assert _png_difference(a, b) is None, _png_difference(a, b)


@pytest.mark.parametrize("group", ["inputs", "positions"])
def test_a_kept_figure_has_the_limits_of_a_new_one(monkeypatch, group):
    """Beyond the pixels: the data limits, the view and the panel positions of a figure drawn into a kept one
    are those of a new figure, to the last bit (an axhline's limits pass through the panel's transform)."""
    import matplotlib.pyplot as plt

    words, signals, kind = plotting.GROUPS[group]
    monkeypatch.setattr(plotting, "_BLANK", {})
    first, second = _varied_runs()[1][0], _varied_runs()[0][0]

    def state(fig):
        fig.canvas.draw()
        return [(ax.dataLim.bounds, ax.get_xlim(), ax.get_ylim(), ax.get_position().bounds) for ax in fig.axes]

    used = plotting._plot_signals(first, signals, "t", True, kind, None, None, (1.0, 5.0), reuse=True)
    plt.close(used)
    plotting._empty(used, len(signals))
    again = plotting._plot_signals(second, signals, "t", True, kind, None, None, None, reuse=True)
    assert again is used
    new = plotting.plot_signals(second, signals, "t", kind=kind)
    assert state(again) == state(new)
    plt.close(new)


def test_a_kept_figure_is_not_reused_under_other_rcparams(tmp_path, monkeypatch):
    """A style changed between two calls (a notebook's plt.style.use): the figure is new, drawn in the new style."""
    import matplotlib.pyplot as plt

    monkeypatch.setattr(plotting, "_BLANK", {})
    runs = _varied_runs()[0][0]
    plotting.save_run_figures(runs, tmp_path / "a", groups=("positions",), path3d=False)
    with plt.rc_context({"ytick.color": "red", "ytick.labelsize": 13}):
        (kept,) = plotting.save_run_figures(runs, tmp_path / "b", groups=("positions",), path3d=False)
        plotting._BLANK.clear()
        (new,) = plotting.save_run_figures(runs, tmp_path / "c", groups=("positions",), path3d=False)
    assert _png_difference(kept, new) is None, _png_difference(kept, new)
    assert _png_difference(kept, tmp_path / "a" / "positions.png") is not None


def test_runs_drawn_over_each_other_stay_visible_and_the_disturbance_changes_are_in_the_legend():
    """Each run is drawn narrower than the ones before it (a −30 % trace drawn last no longer hides the
    nominal and +30 % ones), and the lines marking the disturbance changes have a legend entry."""
    runs = {"nominal": _frame(), "+30 %": _frame(), "−30 %": _frame()}
    fig = plotting.plot_signals(runs, INPUT_NAMES, kind="input")
    widths = [line.get_linewidth() for line in fig.axes[0].get_lines() if line.get_label() in runs]
    assert len(widths) == 3 and widths[0] > widths[1] > widths[2]
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert plotting._STEPS in legend and not plotting._STEPS.startswith("_")


def test_positions_get_a_zoom_inset_where_the_runs_depart_most_from_the_reference():
    """Centimetres on metres: each position panel has an inset with the reference and every run, around the
    time of the largest departure; a run on its reference gets none."""
    t = np.linspace(0.0, 10.0, 200)
    bumped = _frame().assign(x=lambda f: f["x_ref"] + 0.03 * np.exp(-((f["time"] - 6.0) / 0.2) ** 2))
    runs = {"LQR (Riccati)": bumped, "I-SSMPC": _frame(0.0)}
    words, signals, kind = plotting.GROUPS["positions"]
    fig = plotting.plot_signals(runs, signals, kind=kind)
    (inset,) = fig.axes[0].child_axes
    assert len(inset.get_lines()) == 1 + len(runs)  # the reference and each run
    lo, hi = inset.get_xlim()
    assert lo < t[np.argmin(np.abs(t - 6.0))] < hi and hi - lo < 1.0
    assert not fig.axes[1].child_axes  # y: every run on its reference
    assert not plotting.plot_signals(runs, signals, kind="value").axes[0].child_axes


def test_the_3d_path_magnifies_the_departures_and_says_by_how_much():
    """A run 3 cm off a 6 m circle is drawn as reference + k × (run − reference), k named in the legend."""
    t = np.linspace(0.0, 100.0, 1001)
    ref = {"x_ref": 3 * np.cos(2 * np.pi * t / 100), "y_ref": 3 * np.sin(2 * np.pi * t / 100), "z_ref": 1 + 0 * t}
    off = pd.DataFrame({"time": t, **ref, "x": ref["x_ref"] + 0.03, "y": ref["y_ref"], "z": ref["z_ref"]})
    on = off.assign(x=off["x_ref"])
    k = plotting.path_magnification({"a": off, "b": on})
    assert k == 5  # 5 × 3 cm within 4 % of 6 m, 10 × 3 cm not
    ax = plotting.plot_path_3d({"a": off, "b": on}).axes[0]
    (drawn,) = [line for line in ax.get_lines() if line.get_label() == "a"]
    np.testing.assert_allclose(drawn.get_data_3d()[0], ref["x_ref"] + k * 0.03)
    assert any(f"×{k}" in t.get_text() for t in ax.get_legend().get_texts())
    assert plotting.path_magnification({"b": on}) == 1
    flown = plotting.plot_path_3d({"a": off}, magnify=1).axes[0]
    np.testing.assert_allclose(next(iter(flown.get_lines()[1:])).get_data_3d()[0], off["x"])
