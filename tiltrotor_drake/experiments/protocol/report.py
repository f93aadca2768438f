"""report.md of the Chapter 5 protocol, section by section: the settings, the verdicts, the runs, Tables 5 and 6
beside the dissertation's, the γ static floor, the uncertainty cases, the diagnostics and the figures."""

from __future__ import annotations

import datetime
import math
import pathlib
import subprocess
from collections.abc import Mapping, Sequence
from typing import Any

import pandas as pd

from tiltrotor_drake.experiments.figure_groups import GROUPS
from tiltrotor_drake.experiments.protocol.claims import TIE, commanded_beyond_bounds, summary_line
from tiltrotor_drake.experiments.protocol.dissertation import (
    CONTROLLERS,
    LABELS,
    MSE_UNITS,
    SYMBOL,
    TABLE_5,
    TABLE_6,
    TV_UNITS,
)
from tiltrotor_drake.experiments.protocol.runs import (
    CASE_LABELS,
    CASES,
    RUN_LABELS,
    RUNS,
    diagnostic_runs,
    with_overrides,
)
from tiltrotor_drake.experiments.scenarios import chapter5_scenario


def run_label(controller: str, case: str) -> str:
    """A readable run name: "LQR (Appendix A.2), +30 % plant", "NI-SSMPC, diagnostic: …"."""
    if case in CASES:
        return f"{RUN_LABELS.get(controller, controller)}, {CASE_LABELS[case]} plant"
    return f"{RUN_LABELS.get(controller, controller)}, diagnostic `{case}`"


# ----------------------------------------------------------------------------- the settings
def _git_commit() -> str:
    root = pathlib.Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                             timeout=5)
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return "not available"
    if out.returncode != 0:
        return "not available"
    return out.stdout.strip() + (" (with uncommitted changes)" if dirty.stdout.strip() else "")


def _package_version() -> str:
    import importlib.metadata

    try:
        return importlib.metadata.version("tiltrotor_drake")
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def _integral_bound(controller) -> str:
    """How the scenarios read the ±bound on the integral states (4.20–4.21)."""
    if controller.integral_limit == "none":
        return "not enforced (`controller.integral_limit: none`)"
    how = {"anti_windup": "an anti-windup clamp of the integrators", "qp_rows": "hard QP rows (literally (4.20))"}
    return (f"±{controller.state_box.integral:g} on the integral states (4.20–4.21), enforced as "
            + how.get(controller.integral_limit, controller.integral_limit))


def protocol_context(overrides: Sequence[str] = (), duration: float = 100.0) -> list[tuple[str, str]]:
    """(what, value) rows describing the settings the runs used, read from the scenarios themselves."""
    i = with_overrides(chapter5_scenario("i_ssmpc", 0.0, duration), list(overrides))
    ni = with_overrides(chapter5_scenario("ni_ssmpc", 0.0, duration), list(overrides))
    c = i.controller
    terminal = {"lmi": "LMI (3.47)", "riccati": "LQR cost-to-go", "none": "L = Σ_ρ"}
    return [
        ("plant", f"`{i.plant.model}` (the Chapter 2 model), actuator saturation "
                  f"[{i.actuators.thrust_min:g}, {i.actuators.thrust_max:g}] N, ±{i.actuators.torque_max:g} N·m"),
        ("protocol", f"circle (5.1–5.2), Table 4 steps, {duration:g} s per run, ±30 % on masses and inertias"),
        ("QP solver", c.qp_solver),
        ("sample time t_s", f"{c.sample_time * 1e3:g} ms"),
        ("prediction horizon N", f"{c.horizon}"),
        ("control horizon M", f"I-SSMPC {i.control_horizon()}, NI-SSMPC {ni.control_horizon()}"),
        ("terminal cost", terminal.get(c.terminal_cost, c.terminal_cost)),
        ("integral-bound reading", _integral_bound(c) + " (the other reading is run as a diagnostic, see Diagnostics)"),
        ("weights", "Σ_ρ, Σ_λ of (4.43–4.45), converted from mN to SI (docs/design.md: how the controllers are built)"),
        ("LQR baselines", "Appendix A.2's printed gain (K = Keᵀ/1000, ũ = +K·x̃) and the Riccati gain of the weights"),
        ("package version", _package_version()),
        ("git commit", _git_commit()),
        ("date", datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")),
    ]


# ----------------------------------------------------------------------------- sections
def _cell(v: float, fmt: str) -> str:
    return format(v, fmt) if math.isfinite(v) else "–"


def _nominal(frame: pd.DataFrame, row: str, run: str) -> float:
    """``run``'s nominal value in row ``row`` of mse or tv (NaN without that run)."""
    return float(frame.loc[row, f"{run}_nominal"]) if f"{run}_nominal" in frame else float("nan")


def _header(results, wall: float, jobs: int, context: Sequence[tuple[str, str]]) -> list[str]:
    duration = results[0]["duration"] if results else 0
    lines = ["# Chapter 5 reproduction", "",
             f"{len(results)} closed-loop runs of {duration:g} s; wall time {wall:.1f} s with {jobs} job(s).", "",
             "| setting | value |", "|---|---|"]
    return lines + [f"| {k} | {v} |" for k, v in [*context, ("wall time", f"{wall:.1f} s ({jobs} job(s))")]]


def _verdicts(claims) -> list[str]:
    return ["", "## Verdicts on the qualitative claims of Sections 5.5 and 7", "",
            "Claims about \"the LQR\" are decided against the dissertation's own LQR (Appendix A.2's gain); the "
            "project's Riccati LQR is shown beside it. Values within 1 % are ties.", "",
            "| claim | verdict | numbers (nominal case) | reason |", "|---|---|---|---|",
            *(f"| {c['claim']} | **{c['verdict']}** | {c['numbers']} | {c['reason'] or '–'} |" for c in claims),
            "", summary_line(claims)]


def _runs(results) -> list[str]:
    lines = ["", "## Runs", "",
             "Commanded beyond bounds: the samples × inputs where the controller asked for more than an actuator "
             "bound (the saturation clipped them, so the applied inputs stay within), per input with the "
             "commanded value furthest out.", "",
             "| run | status | wall [s] | real-time factor | median QP solve [ms] | fallback steps "
             "| commanded beyond bounds |", "|---|---|---|---|---|---|---|"]
    for r in results:
        m = r["metrics"]
        rtf = r.get("simulated_s", 0) / r["wall_time_s"] if r.get("wall_time_s") else float("nan")
        solve = m.get("solve_time_median_s", float("nan")) * 1e3
        lines.append(f"| {run_label(r['controller'], r['case'])} | {r['status']} {r.get('reason', '')} | "
                     f"{r['wall_time_s']:.1f} | {rtf:.1f} | {_cell(solve, '.3g')} | {m.get('fallback_steps', 0)} | "
                     f"{commanded_beyond_bounds(m)} |")
    return lines


def _side_by_side(ours: pd.DataFrame, theirs: dict, units: dict, title: str, fmt: str) -> list[str]:
    """Our nominal values of one table beside the dissertation's, with their ratios."""
    head = ["LQR (A.2) ours", "LQR (Riccati) ours", "LQR diss.", "A.2 / diss."]
    for c in ("i_ssmpc", "ni_ssmpc"):
        head += [f"{RUN_LABELS[c]} ours", f"{RUN_LABELS[c]} diss.", "ratio"]
    out = ["", f"## {title} (nominal case)", "", "| | unit | " + " | ".join(head) + " |",
           "|---|---|" + "---|" * len(head)]
    for row in ours.index:
        d = theirs[row]
        a2 = _nominal(ours, row, "lqr_a2")
        cells = [_cell(a2, fmt), _cell(_nominal(ours, row, "lqr"), fmt), format(d["lqr"], fmt), _cell(a2 / d["lqr"], ".2f")]
        for c in ("i_ssmpc", "ni_ssmpc"):
            v = _nominal(ours, row, c)
            cells += [_cell(v, fmt), format(d[c], fmt), _cell(v / d[c], ".2f")]
        out.append(f"| {SYMBOL[row]} | {units[row]} | " + " | ".join(cells) + " |")
    return out


def _tables_5_and_6(mse: pd.DataFrame, tv: pd.DataFrame) -> list[str]:
    return [*_side_by_side(tv, TABLE_5, TV_UNITS, "Table 5: total variation of the inputs", ".4g"),
            "", "TV = Σ_k |u(k+1) − u(k)| over the 12 ms control samples. The dissertation does not state the unit "
            "of Table 5; its model works in mN, and the ratios here (about 1 for the MPCs and the A.2 LQR on f_r, "
            "f_l) say its table is in N and N·m.",
            *_side_by_side(mse, TABLE_6, MSE_UNITS, "Table 6: MSE of the error states", ".3g")]


def _flagged(v: float, f: float) -> str:
    return _cell(v, ".4f") + (" (below)" if math.isfinite(v) and v < f * (1 - TIE) else "")


def _floor(mse: pd.DataFrame, floor: Mapping[str, float] | None) -> list[str]:
    """The static floor of the angle MSEs beside ours and Table 6's, which are flagged where below it."""
    if not floor:
        return []
    lines = ["", "## The static floor of the angle MSEs", "",
             "Where any controller that holds x, y, z and ψ must settle under the Table 4 forces: "
             "B(q)u + F_ext = G(q), ten equations in φ, θ, α_r, α_l, γ₁, γ₂ and the four inputs. "
             "The floor is the time average of (settled − hover equilibrium)² over the run; transients add to it.",
             "", "| | unit | static floor | " + " | ".join(f"{RUN_LABELS[c]} ours" for c in RUNS)
             + " | " + " | ".join(f"{LABELS[c]} diss." for c in CONTROLLERS) + " |",
             "|---|---|---|" + "---|" * (len(RUNS) + len(CONTROLLERS))]
    for s, f in floor.items():
        lines.append(f"| {SYMBOL[s]} | rad² | {f:.4f} | " + " | ".join(_flagged(_nominal(mse, s, c), f) for c in RUNS)
                     + " | " + " | ".join(_flagged(TABLE_6[s][c], f) for c in CONTROLLERS) + " |")
    below = [f"{SYMBOL[s]} ({', '.join(LABELS[c] for c in CONTROLLERS if TABLE_6[s][c] < f * (1 - TIE))})"
             for s, f in floor.items() if any(TABLE_6[s][c] < f * (1 - TIE) for c in CONTROLLERS)]
    return lines + ["", "\"(below)\": more than 1 % under the floor, which a controller that settles on this model "
                    "cannot reach (transients can lower an MSE only by brief overshoots towards the reference). "
                    + (f"Table 6 is below it on {', '.join(below)}: the dissertation's plant did not settle where "
                       "this one does." if below else "")]


def _readable(frame: pd.DataFrame, units: dict, fmt: str) -> str:
    """A table with a column per run and case, named in words."""
    cols = list(frame.columns)
    names = [f"{RUN_LABELS.get(run, run)}, {CASE_LABELS.get(case, case)}" for run, case in (c.rsplit("_", 1) for c in cols)]
    out = ["| | unit | " + " | ".join(names) + " |", "|---|---|" + "---|" * len(cols)]
    for row in frame.index:
        out.append(f"| {SYMBOL[row]} | {units[row]} | " + " | ".join(_cell(float(frame.loc[row, c]), fmt) for c in cols) + " |")
    return "\n".join(out)


def _uncertainty(mse: pd.DataFrame, tv: pd.DataFrame) -> list[str]:
    return ["", "## Uncertainty cases (±30 % on masses and inertias of the simulated plant)", "",
            "MSE of the error states:", "", _readable(mse, MSE_UNITS, ".3g"), "",
            "Total variation of the inputs:", "", _readable(tv, TV_UNITS, ".4g")]


def _diagnostics(results) -> list[str]:
    """The diagnostic runs beside the protocol's nominal runs (nothing without diagnostic runs)."""
    diag = [r for r in results if r["case"] not in CASES]
    if not diag:
        return []
    words = {label: w for label, (_, _, w) in diagnostic_runs().items()}
    base = [r for r in results if r["case"] == "nominal" and r["controller"] in RUNS]
    keys = ("mse_x", "mse_y", "mse_z", "tv_f_r", "tv_f_l", "tv_tau_r", "tv_tau_l")
    lines = ["", "## Diagnostics (nominal case): what changes the MPC results", "",
             "| run | what changes | MSE x [m²] | MSE y [m²] | MSE z [m²] | TV f_r [N] | TV f_l [N] | TV τ_r [N·m] | TV τ_l [N·m] |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(base, key=lambda r: RUNS.index(r["controller"])) + diag:
        m = r["metrics"]
        what = "the protocol's run" if r["case"] in CASES else words.get(r["case"], r["case"])
        lines.append(f"| {run_label(r['controller'], r['case'])} | {what} | "
                     + " | ".join(_cell(m.get(k, float("nan")), ".3g") for k in keys) + " |")
    return lines


def _figure_links(figs: Sequence[str], prefix: str) -> list[str]:
    """Image links to the figures named ``<prefix><group>.png``, in the order of the figure groups."""
    order = {**{name: (i, words) for i, (name, (words, _, _)) in enumerate(GROUPS.items())},
             "path3d": (len(GROUPS), "3-D path, axes equally scaled")}
    mine = [(order[f[len(prefix):-4]], f) for f in figs if f.startswith(prefix) and f[len(prefix):-4] in order]
    return [f"![{words}](figures/{f})" for (_, words), f in sorted(mine)]


def _figures(out_dir: pathlib.Path) -> list[str]:
    """The figures found in ``out_dir/figures``: the nominal case, then each run under ±30 %."""
    figs = sorted(p.name for p in (out_dir / "figures").glob("*.png")) if (out_dir / "figures").exists() else []
    if not figs:
        return []
    lines = ["", "## Figures", ""]
    if nominal := _figure_links(figs, "nominal_"):
        lines += ["### Nominal case: the four controllers", "", *nominal, ""]
    for run in RUNS:
        if links := _figure_links(figs, f"uncertainty_{run}_"):
            lines += [f"### {RUN_LABELS[run]} under ±30 % uncertainty", "", *links, ""]
    return lines


def write_report(out_dir: pathlib.Path, results: list[dict[str, Any]], mse: pd.DataFrame, tv: pd.DataFrame,
                 claims: Sequence[Mapping[str, Any]], wall: float, jobs: int,
                 context: Sequence[tuple[str, str]] = (), floor: Mapping[str, float] | None = None) -> pathlib.Path:
    """report.md: context, the verdicts, runs, our Tables 5 and 6 beside the dissertation's, floor, diagnostics, figures."""
    lines = [*_header(results, wall, jobs, context), *_verdicts(claims), *_runs(results), *_tables_5_and_6(mse, tv),
             *_floor(mse, floor), *_uncertainty(mse, tv), *_diagnostics(results), *_figures(out_dir)]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path
