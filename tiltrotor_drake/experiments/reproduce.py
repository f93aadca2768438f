"""``tiltrotor reproduce``: the Chapter 5 protocol end to end, beside the dissertation's Tables 5 and 6.

Twelve runs — {LQR (Appendix A.2), LQR (Riccati), I-SSMPC, NI-SSMPC} × {nominal, +30 %,
−30 %} — on the embedded default scenarios (:func:`tiltrotor_drake.experiments.scenarios.chapter5_scenario`,
identical to ``diagrams/ch5_*.yaml``), and (by default) the nominal diagnostic runs that
measure why a claim differs. Then ``mse.csv``, ``tv.csv``, ``report.md`` and figures in
the style of Figures 9–20.

Two baselines. The dissertation's LQR is the gain printed in Appendix A.2 (shipped as
package data, :func:`tiltrotor_drake.control.lqr.appendix_a2_gain`); the project's own LQR is
the Riccati design for the printed weights (4.43–4.45), which is 4.6× smaller and much
smoother. Every claim that involves "the LQR" is checked against A.2, with the Riccati
LQR shown beside it.

Each qualitative claim of Sections 5.5 and 7 ends in one verdict:

* **reproduced** — holds with both LQRs (or involves no LQR);
* **reproduced with the dissertation's LQR** — holds with A.2, not with the Riccati LQR;
* **not reproducible on this model** — a physical fact of the model forbids it, computed
  here: the load-angle claim against the γ *static floor* (:func:`static_mse_floor`);
* **differs** — does not hold; the report gives the measured cause (ties, the diagnostic
  runs that do or do not flip it, the ratios to the dissertation's tables).

Values within 1 % of each other are a tie, and a tie is not "lower".
"""

from __future__ import annotations

import argparse
import concurrent.futures
import datetime
import json
import math
import pathlib
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from tiltrotor_drake.control.qp import QpBackend
from tiltrotor_drake.errors import ArgumentParser, positive_float, positive_int
from tiltrotor_drake.experiments import workers
from tiltrotor_drake.experiments.figure_groups import DEFAULT_GROUPS, GROUPS, figure_columns
from tiltrotor_drake.experiments.outputs import TIME_SERIES_PARQUET, check_output_dir
from tiltrotor_drake.experiments.scenarios import _parse_enum, chapter5_scenario, scenario_from_dict
from tiltrotor_drake.experiments.simulate import run_scenario
from tiltrotor_drake.model.equilibrium import EQUILIBRIUM_KEYS, hover_equilibrium
from tiltrotor_drake.model.kernel import float_kernel
from tiltrotor_drake.model.params import COORDINATE_NAMES, INPUT_NAMES

#: The dissertation's three controllers (the columns of Tables 5 and 6).
CONTROLLERS: tuple[str, ...] = ("lqr", "i_ssmpc", "ni_ssmpc")
#: Every controller run by the protocol: the three, plus the dissertation's own LQR gain (Appendix A.2).
RUNS: tuple[str, ...] = ("lqr_a2", "lqr", "i_ssmpc", "ni_ssmpc")
#: The LQR baselines, the dissertation's first: claims are decided against it.
BASELINES: tuple[str, ...] = ("lqr_a2", "lqr")
CASES: dict[str, float] = {"nominal": 0.0, "plus30": 0.3, "minus30": -0.3}
#: The dissertation's names of its three controllers (as in Tables 5 and 6).
LABELS = {"lqr": "LQR", "i_ssmpc": "I-SSMPC", "ni_ssmpc": "NI-SSMPC"}
#: Readable names of the protocol's runs: two LQRs, told apart.
RUN_LABELS = {"lqr_a2": "LQR (Appendix A.2)", "lqr": "LQR (Riccati)", "i_ssmpc": "I-SSMPC", "ni_ssmpc": "NI-SSMPC"}
CASE_LABELS = {"nominal": "nominal", "plus30": "+30 %", "minus30": "−30 %"}
#: run name → (controller kind, LQR gain) of :func:`~tiltrotor_drake.experiments.scenarios.chapter5_scenario`.
RUN_SETUP: dict[str, tuple[str, str]] = {"lqr_a2": ("lqr", "appendix_a2"), "lqr": ("lqr", "riccati"),
                                         "i_ssmpc": ("i_ssmpc", "riccati"), "ni_ssmpc": ("ni_ssmpc", "riccati")}
#: Relative difference under which two values are a tie.
TIE: float = 0.01
VERDICTS: tuple[str, ...] = ("reproduced", "reproduced with the dissertation's LQR",
                             "not reproducible on this model", "differs")

#: Table 5 of the dissertation (TV index, nominal case; units as printed).
TABLE_5: dict[str, dict[str, float]] = {
    "f_r": {"lqr": 24.681662, "i_ssmpc": 14.171920, "ni_ssmpc": 17.427798},
    "f_l": {"lqr": 22.775579, "i_ssmpc": 13.044563, "ni_ssmpc": 16.526173},
    "tau_r": {"lqr": 4.594553, "i_ssmpc": 3.891857, "ni_ssmpc": 4.362787},
    "tau_l": {"lqr": 6.005928, "i_ssmpc": 5.260038, "ni_ssmpc": 6.226658},
}
#: Table 6 of the dissertation (MSE index, nominal case) [m², rad²].
TABLE_6: dict[str, dict[str, float]] = {
    "x": {"lqr": 0.001327, "i_ssmpc": 0.000326, "ni_ssmpc": 0.000293},
    "y": {"lqr": 0.000267, "i_ssmpc": 0.000075, "ni_ssmpc": 0.000068},
    "z": {"lqr": 0.000043, "i_ssmpc": 0.000005, "ni_ssmpc": 0.000006},
    "phi": {"lqr": 0.002986, "i_ssmpc": 0.002293, "ni_ssmpc": 0.002290},
    "theta": {"lqr": 0.009667, "i_ssmpc": 0.008594, "ni_ssmpc": 0.008568},
    "psi": {"lqr": 0.000148, "i_ssmpc": 0.000059, "ni_ssmpc": 0.000050},
    "alpha_r": {"lqr": 0.030251, "i_ssmpc": 0.025467, "ni_ssmpc": 0.025455},
    "alpha_l": {"lqr": 0.012984, "i_ssmpc": 0.011369, "ni_ssmpc": 0.011358},
    "gamma_1": {"lqr": 0.008005, "i_ssmpc": 0.013034, "ni_ssmpc": 0.013028},
    "gamma_2": {"lqr": 0.012706, "i_ssmpc": 0.015684, "ni_ssmpc": 0.015669},
}
#: Units of the rows of mse.csv and tv.csv.
MSE_UNITS = {c: ("m²" if c in ("x", "y", "z") else "rad²") for c in COORDINATE_NAMES}
TV_UNITS = {"f_r": "N", "f_l": "N", "tau_r": "N·m", "tau_l": "N·m"}
_SYMBOL = {"x": "x", "y": "y", "z": "z", "phi": "φ", "theta": "θ", "psi": "ψ", "alpha_r": "α_r", "alpha_l": "α_l",
           "gamma_1": "γ₁", "gamma_2": "γ₂", "f_r": "f_r", "f_l": "f_l", "tau_r": "τ_r", "tau_l": "τ_l"}


# ----------------------------------------------------------------------------- diagnostics
def diagnostic_runs() -> dict[str, tuple[str, list[str], str]]:
    """The nominal MPC variants that measure why a claim differs: label → (controller, overrides, what changes).

    The integral-bound variant is the *other* reading of the ±bound on the integral states
    (4.20–4.21) than the scenarios' default: no bound if the default has one, the
    anti-windup clamp if the default has none.
    """
    default = chapter5_scenario("i_ssmpc").controller.integral_limit
    if default == "none":
        other, name, words = "anti_windup", "integral_clamp", "the ±0.5 integral bound as an anti-windup clamp"
    else:
        other, name, words = "none", "no_integral_bound", "without the bound on the integral states"
    return {
        f"i_ssmpc_{name}": ("i_ssmpc", [f"controller.integral_limit={other}"], words),
        f"ni_ssmpc_{name}": ("ni_ssmpc", [f"controller.integral_limit={other}"], words),
        "ni_ssmpc_riccati_M5": ("ni_ssmpc", ["controller.terminal_cost=riccati", "controller.control_horizon=5"],
                                "terminal weight = the LQR cost-to-go and M = N = 5 (no move blocking)"),
        "ni_ssmpc_riccati_M5_unconstrained": ("ni_ssmpc", ["controller.terminal_cost=riccati", "controller.control_horizon=5",
                                                           "controller.state_constraints=false",
                                                           "controller.integral_limit=none"],
                                              "as above, without state constraints and integral bound "
                                              "(must equal the Riccati LQR, Section 5.5)"),
    }


def _diagnostic_causes(labels: Sequence[str]) -> dict[str, tuple[str, dict[str, str]]]:
    """Cause → (words, {controller: diagnostic label}) among the diagnostic runs present."""
    causes: dict[str, tuple[str, dict[str, str]]] = {}
    for suffix, words in (("no_integral_bound", "the integral-bound reading (without the ±0.5 bound)"),
                          ("integral_clamp", "the integral-bound reading (with the ±0.5 anti-windup clamp)")):
        runs = {c: f"{c}_{suffix}" for c in ("i_ssmpc", "ni_ssmpc") if f"{c}_{suffix}" in labels}
        if runs:
            causes["integral_bound"] = (words, runs)
    if "ni_ssmpc_riccati_M5" in labels:
        causes["move_blocking"] = ("move blocking with the LMI terminal weight (NI-SSMPC with the LQR "
                                   "cost-to-go and M = N)", {"ni_ssmpc": "ni_ssmpc_riccati_M5"})
    return causes


# ----------------------------------------------------------------------------- the γ static floor
def static_settled(steps: Sequence[Any], duration: float, params=None, yaw: float = 0.0) -> pd.DataFrame:
    """Where any controller holding x, y, z and ψ must settle under piecewise-constant steps.

    With x, y, z and ψ held and the vehicle at rest, the equations of motion reduce to
    B(q)·u + F_ext = G(q): ten equations in the ten unknowns (φ, θ, α_r, α_l, γ₁, γ₂, f_r,
    f_l, τ_r, τ_l) (:func:`~tiltrotor_drake.model.equilibrium.hover_equilibrium` with
    ``disturbance``). The settled load angles are therefore fixed by the statics and no
    settling controller can change them. ``steps``: objects with ``dof``, ``value`` [N,
    N·m], ``time`` [s] (switched on and kept, as Table 4). Returns one row per interval
    ``[start, end)`` of [0, duration] with the settled values and the reference (force-free)
    equilibrium in ``<key>_ref`` columns.
    """
    for i, s in enumerate(steps):
        if s.dof not in COORDINATE_NAMES:
            raise ValueError(f"steps[{i}].dof: unknown coordinate {s.dof!r}")
    if not (math.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be positive, got {duration}")
    reference = hover_equilibrium(params, yaw=yaw)
    times = sorted({0.0, *(float(s.time) for s in steps if 0.0 < s.time < duration)})
    rows = []
    for k, start in enumerate(times):
        F = np.zeros(len(COORDINATE_NAMES))
        for s in steps:
            if s.time <= start:
                F[COORDINATE_NAMES.index(s.dof)] += s.value
        eq = hover_equilibrium(params, yaw=yaw, disturbance=F) if np.any(F) else reference
        end = times[k + 1] if k + 1 < len(times) else duration
        rows.append({"start": start, "end": end, **eq.as_dict(),
                     **{f"{key}_ref": v for key, v in reference.as_dict().items()}})
    return pd.DataFrame(rows, columns=["start", "end", *EQUILIBRIUM_KEYS, *(f"{k}_ref" for k in EQUILIBRIUM_KEYS)])


def static_mse_floor(steps: Sequence[Any], duration: float, params=None, yaw: float = 0.0) -> dict[str, float]:
    """MSE [rad²] of φ, θ, α_r, α_l, γ₁, γ₂ about the hover equilibrium if every interval sat at its settled value.

    The time average of (q_settled − q*)² over [0, duration] (:func:`static_settled`):
    the part of Table 6's angle MSEs that no settling controller removes. Transients add
    to it (they can lower it only by overshooting towards the reference, briefly). Over
    the Table 4 steps and 100 s it is 0.0128 rad² for γ₁ and 0.0156 rad² for γ₂ on this
    model: the dissertation's MPCs (0.0130 / 0.0157) sit on it, its LQR (0.0080 / 0.0127)
    is below it.
    """
    frame = static_settled(steps, duration, params, yaw)
    w = (frame["end"] - frame["start"]).to_numpy() / duration
    return {c: float(np.sum(w * (frame[c] - frame[f"{c}_ref"]).to_numpy() ** 2))
            for c in ("phi", "theta", "alpha_r", "alpha_l", "gamma_1", "gamma_2")}


def protocol_floor(duration: float) -> dict[str, float]:
    """:func:`static_mse_floor` over the protocol's Table 4 steps and ``duration`` [s] (a plain task for a worker,
    which has the model kernel loaded; the main process then never loads it)."""
    return static_mse_floor(chapter5_scenario("lqr", 0.0, duration).disturbances.steps, duration)


def settled_curve(frame: pd.DataFrame, params=None) -> pd.DataFrame | None:
    """The static settled angles along a logged run (from its ``F_*`` columns), for plotting."""
    cols = [f"F_{c}" for c in COORDINATE_NAMES]
    if not set(cols) <= set(frame.columns) or len(frame) < 2:
        return None
    F = frame[cols].to_numpy()
    change = np.r_[0, 1 + np.flatnonzero(np.any(np.abs(np.diff(F, axis=0)) > 1e-12, axis=1))]
    t = frame["time"].to_numpy()
    rows = []
    for j, i in enumerate(change):
        eq = hover_equilibrium(params, yaw=float(frame["psi_ref"].iloc[i]) if "psi_ref" in frame else 0.0,
                               disturbance=F[i])
        end = t[change[j + 1]] if j + 1 < len(change) else t[-1]
        rows += [{"time": t[i], **eq.as_dict()}, {"time": end, **eq.as_dict()}]
    return pd.DataFrame(rows)


# ----------------------------------------------------------------------------- running
def _run_one(job: dict[str, Any]) -> dict[str, Any]:
    """Worker: run one scenario from plain values, save its time series, return metrics (never raises)."""
    t0 = time.perf_counter()
    try:
        kind, gain = RUN_SETUP[job["controller"]]
        scenario = chapter5_scenario(kind, job["uncertainty"], job["duration"], gain=gain)
        scenario = _with_overrides(scenario, job.get("overrides", []))
        results = run_scenario(scenario)
        path = pathlib.Path(job["out"]) / "runs" / f"{job['controller']}_{job['case']}.parquet"
        path.parent.mkdir(parents=True, exist_ok=True)
        results.frame.to_parquet(path, **TIME_SERIES_PARQUET)
        return {**job, "status": results.status, "reason": results.reason, "metrics": results.metrics,
                "wall_time_s": results.wall_time, "simulated_s": results.simulated_time, "frame": str(path)}
    except Exception as err:
        return {**job, "status": "failed", "reason": f"{type(err).__name__}: {err}", "metrics": {},
                "wall_time_s": time.perf_counter() - t0}


def _with_overrides(scenario, overrides: list[str]):
    if not overrides:
        return scenario
    return scenario_from_dict(scenario.to_dict(), overrides)


def _lqr_overrides(overrides: list[str]) -> list[str]:
    """The MPC-only overrides (the QP solver) do not apply to an LQR run."""
    return [o for o in overrides if not o.startswith("controller.qp_solver=")]


def worker_pool(jobs: int) -> concurrent.futures.ProcessPoolExecutor | None:
    """``jobs`` worker processes forked from a server that has imported the toolkit (spawned where there is
    none; :mod:`tiltrotor_drake.experiments.workers`), or None for ``jobs`` ≤ 1. They get plain configs."""
    return workers.pool(jobs)


def run_protocol(out_dir: pathlib.Path, jobs: int = 1, duration: float = 100.0, overrides: list[str] | None = None,
                 progress: bool = True, controllers: Sequence[str] = RUNS, cases: Sequence[str] = tuple(CASES),
                 diagnostics: bool = False, pool: concurrent.futures.Executor | None = None,
                 on_result: Callable[[dict[str, Any]], None] | None = None) -> list[dict[str, Any]]:
    """Run the twelve (or the selected) Chapter 5 runs, ``jobs`` at a time, in separate processes.

    ``controllers``: names of :data:`RUNS`. With ``diagnostics`` the nominal runs of
    :func:`diagnostic_runs` are added (``case`` = their label). ``pool``: the worker pool to
    run them on (:func:`worker_pool`; kept open for the figures), else one made for ``jobs``.
    ``on_result``: called with each result as it arrives (e.g. to start the figures whose runs are done).
    """
    unknown = [c for c in controllers if c not in RUN_SETUP]
    if unknown:
        raise ValueError(f"controllers: unknown {unknown} (choose from {', '.join(RUNS)})")
    overrides = list(overrides or [])
    todo = [{"controller": c, "case": k, "uncertainty": CASES[k], "duration": duration, "out": str(out_dir),
             "overrides": _lqr_overrides(overrides) if c.startswith("lqr") else overrides}
            for k in cases for c in controllers]
    if diagnostics:
        todo += [{"controller": c, "case": label, "uncertainty": 0.0, "duration": duration, "out": str(out_dir),
                  "overrides": overrides + extra} for label, (c, extra, _) in diagnostic_runs().items()]
    float_kernel()  # compile (or load) the model kernel once here, not in every worker at the same time
    results = []
    bar = None
    if progress:
        from tqdm import tqdm  # progress bar only

        bar = tqdm(total=len(todo), desc="Chapter 5", unit="run", file=sys.stderr)

    def finished(r: dict[str, Any]) -> None:
        results.append(r)
        if on_result is not None:
            on_result(r)
        if bar is not None:
            bar.set_postfix_str(f"{r['controller']} {r['case']}: {r['status']}", refresh=False)
            bar.update(1)

    own = pool is None and jobs > 1
    if own:
        pool = worker_pool(jobs)
    if pool is None:
        for job in todo:
            if bar is not None:
                bar.set_postfix_str(f"running {job['controller']} {job['case']}")
            finished(_run_one(job))
    else:
        try:
            futures = [pool.submit(_run_one, job) for job in todo]
            if bar is not None:
                first = ", ".join(f"{j['controller']} {j['case']}" for j in todo[:jobs])
                bar.set_postfix_str(f"running {first}")
            for future in concurrent.futures.as_completed(futures):
                finished(future.result())
        finally:
            if own:
                pool.shutdown()
        order = {(j["controller"], j["case"]): i for i, j in enumerate(todo)}
        results.sort(key=lambda r: order[(r["controller"], r["case"])])
    if bar is not None:
        bar.close()
    return results


def tables(results: list[dict[str, Any]]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """mse (rows: the 10 coordinates) [m², rad²] and tv (rows: the 4 inputs) [N, N·m]; columns ``<run>_<case>``."""
    mse, tv = {}, {}
    for r in sorted((r for r in results if r["case"] in CASES),
                    key=lambda r: (list(CASES).index(r["case"]), RUNS.index(r["controller"]) if r["controller"] in RUNS else 9)):
        col = f"{r['controller']}_{r['case']}"
        m = r["metrics"]
        mse[col] = [m.get(f"mse_{c}", np.nan) for c in COORDINATE_NAMES]
        tv[col] = [m.get(f"tv_{u}", np.nan) for u in INPUT_NAMES]
    return (pd.DataFrame(mse, index=list(COORDINATE_NAMES)), pd.DataFrame(tv, index=list(INPUT_NAMES)))


# ----------------------------------------------------------------------------- claims
def _fmt(v: float) -> str:
    return "nan" if not math.isfinite(v) else f"{v:.3g}"


def is_tie(a: float, b: float, tie: float = TIE) -> bool:
    """True if a and b are within ``tie`` (relative to the larger magnitude) of each other."""
    scale = max(abs(a), abs(b))
    return scale == 0 or abs(a - b) <= tie * scale


def _compare(pairs: Sequence[tuple[str, str]], value: Callable[[str], float]) -> tuple[bool, list[str]]:
    """All ``smaller < larger`` pairs hold beyond a tie? And the pairs that do not (in words)."""
    broken = []
    for small, large in pairs:
        a, b = value(small), value(large)
        if not (math.isfinite(a) and math.isfinite(b)):
            broken.append(f"{RUN_LABELS.get(small, small)} or {RUN_LABELS.get(large, large)} missing")
        elif is_tie(a, b):
            broken.append(f"{RUN_LABELS.get(small, small)} {_fmt(a)} ties {RUN_LABELS.get(large, large)} {_fmt(b)} (within 1 %)")
        elif a > b:
            broken.append(f"{RUN_LABELS.get(small, small)} {_fmt(a)} > {RUN_LABELS.get(large, large)} {_fmt(b)}")
    return not broken, broken


class _Comparison:
    """A claim made of "a < b" relations between controllers on one index; "lqr" stands for the baseline."""

    def __init__(self, text: str, metric: str, pairs: Sequence[tuple[str, str]], table: dict | None, unit: str):
        self.text, self.metric, self.pairs, self.table, self.unit = text, metric, list(pairs), table, unit

    def runs(self) -> list[str]:
        return sorted({r for p in self.pairs for r in p}, key=CONTROLLERS.index)

    def with_baseline(self, baseline: str) -> list[tuple[str, str]]:
        return [tuple(baseline if r == "lqr" else r for r in p) for p in self.pairs]


def _metric_value(metrics: Mapping[str, float], metric: str) -> float:
    if metric == "mse_position":
        return float(sum(metrics.get(f"mse_{s}", np.nan) for s in ("x", "y", "z")))
    return float(metrics.get(metric, np.nan))


def _table_value(table: dict, metric: str, controller: str) -> float:
    if metric == "mse_position":
        return float(sum(table[s][controller] for s in ("x", "y", "z")))
    return float(table[metric.split("_", 1)[1]][controller])


def _comparisons() -> list[_Comparison]:
    out = []
    for u in ("f_r", "f_l"):
        out.append(_Comparison(f"both MPCs have lower TV than LQR on {u}", f"tv_{u}",
                               [("i_ssmpc", "lqr"), ("ni_ssmpc", "lqr")], TABLE_5, TV_UNITS[u]))
    for u in INPUT_NAMES:
        out.append(_Comparison(f"I-SSMPC has the lowest TV on {u}", f"tv_{u}",
                               [("i_ssmpc", "lqr"), ("i_ssmpc", "ni_ssmpc")], TABLE_5, TV_UNITS[u]))
    for s in ("x", "y", "z"):
        out.append(_Comparison(f"both MPCs have lower MSE than LQR on {s}", f"mse_{s}",
                               [("i_ssmpc", "lqr"), ("ni_ssmpc", "lqr")], TABLE_6, "m²"))
    out.append(_Comparison("NI-SSMPC has the lowest position MSE (x + y + z)", "mse_position",
                           [("ni_ssmpc", "lqr"), ("ni_ssmpc", "i_ssmpc")], TABLE_6, "m²"))
    for s in ("gamma_1", "gamma_2"):
        out.append(_Comparison(f"LQR has lower MSE than both MPCs on {s}", f"mse_{s}",
                               [("lqr", "i_ssmpc"), ("lqr", "ni_ssmpc")], TABLE_6, "rad²"))
    return out


def _claim(text: str, verdict: str, numbers: str, reason: str = "") -> dict[str, Any]:
    return {"claim": text, "verdict": verdict, "pass": verdict in VERDICTS[:2], "numbers": numbers, "reason": reason}


def _floor_reason(comp: _Comparison, value: Callable[[str], float], floor: Mapping[str, float] | None,
                  present: Sequence[str]) -> str:
    """The γ static floor explains the claim if the dissertation's LQR is below it and all our runs are on or above it."""
    name = comp.metric.removeprefix("mse_")
    if floor is None or name not in floor or not name.startswith("gamma") or floor[name] <= 0:
        return ""
    f = floor[name]
    diss = {c: TABLE_6[name][c] for c in CONTROLLERS}
    ours = {r: value(r) for r in present}
    if not (diss["lqr"] < f * (1 - TIE) and all(math.isfinite(v) and v >= f * (1 - TIE) for v in ours.values())):
        return ""
    return (f"the static floor of the {_SYMBOL[name]} MSE over the Table 4 steps is {f:.4f} rad² and Table 6's LQR "
            f"({diss['lqr']:.4f}, {diss['lqr'] / f:.2f}× the floor) is below it, where no controller that settles on "
            f"this model can go. Once x, y, z, ψ are held the settled load angles solve B(q)u + F_ext = G(q) "
            f"(10 equations, 10 unknowns), so the controller cannot change them. Table 6's MPCs sit on the floor "
            f"({diss['i_ssmpc']:.4f} / {diss['ni_ssmpc']:.4f}, {diss['i_ssmpc'] / f:.2f}× / {diss['ni_ssmpc'] / f:.2f}×); "
            "ours: " + ", ".join(f"{RUN_LABELS[r]} {v:.4f} ({v / f:.2f}×)" for r, v in ours.items()))


def _measured_cause(comp: _Comparison, value: Callable[[str], float], broken: list[str],
                    diagnostics: Mapping[str, Mapping[str, float]], baseline: str, holds_riccati: bool) -> str:
    """Why a comparison fails against ``baseline``: ties, diagnostic runs that flip it, ratios to the tables."""
    parts = [f"with {'the dissertation’s' if baseline == 'lqr_a2' else 'the Riccati'} LQR: " + "; ".join(broken)]
    if holds_riccati:
        parts.append("it holds with the Riccati LQR")
    flips = []
    for words, runs in _diagnostic_causes(list(diagnostics)).values():
        if not any(c in runs for c in comp.runs()):
            continue
        subst = {c: diagnostics[label] for c, label in runs.items()}

        def v2(r, subst=subst):
            return _metric_value(subst[r], comp.metric) if r in subst else value(r)

        ok, _ = _compare(comp.with_baseline(baseline), v2)
        changed = ", ".join(f"{RUN_LABELS[c]} {_fmt(value(c))} → {_fmt(v2(c))}" for c in runs if c in comp.runs())
        parts.append(f"{words}: {changed} ({'the claim then holds' if ok else 'still does not hold'})")
        if ok:
            flips.append(words)
    if comp.table is not None:
        ratios = {r: value(r) / _table_value(comp.table, comp.metric, "lqr" if r == "lqr_a2" else r)
                  for r in ([baseline] + [c for c in comp.runs() if c != "lqr"])}
        worst = max(ratios, key=lambda r: abs(math.log(ratios[r])) if ratios[r] > 0 and math.isfinite(ratios[r]) else 0)
        cause = (f"measured cause: {' and '.join(flips)}" if flips else
                 "no diagnostic run flips it; the largest departure from the dissertation's table is "
                 f"{RUN_LABELS[worst]} at {ratios[worst]:.2f}× its value (ours / dissertation's: "
                 + ", ".join(f"{RUN_LABELS[r]} {q:.2f}×" for r, q in ratios.items()) + ")")
    else:
        cause = f"measured cause: {' and '.join(flips)}" if flips else "no diagnostic run flips it"
    if any("ties" in b for b in broken) and not flips:
        cause = "a tie within 1 %; " + cause
    return cause + ". " + "; ".join(parts)


def check_claims(results: list[dict[str, Any]], mse: pd.DataFrame, tv: pd.DataFrame,
                 floor: Mapping[str, float] | None = None) -> list[dict[str, Any]]:
    """The qualitative claims of Sections 5.5 and 7, each with its verdict, numbers and reason.

    ``floor``: the static MSE floor of :func:`static_mse_floor` that the "not
    reproducible on this model" verdict of the load-angle claims rests on (default: computed
    for the Table 4 steps over the runs' duration; ``{}``: none).
    """
    claims: list[dict[str, Any]] = []
    if floor is None and results:
        duration = float(results[0].get("duration", 100.0))
        floor = static_mse_floor(chapter5_scenario("lqr", 0.0, duration).disturbances.steps, duration)
    by = {(r["controller"], r["case"]): r for r in results}
    diagnostics = {r["case"]: r["metrics"] for r in results if r["case"] not in CASES and r["status"] == "ok"}
    def done(c):
        return (c, "nominal") in by and by[(c, "nominal")]["status"] == "ok"

    baselines = [b for b in BASELINES if done(b)]
    need = ["i_ssmpc", "ni_ssmpc"]
    if all(done(c) for c in need) and baselines:
        present = [c for c in RUNS if done(c)]
        nominal = {c: by[(c, "nominal")]["metrics"] for c in present}
        decide = baselines[0]  # the dissertation's LQR when it ran
        for comp in _comparisons():
            def value(r, comp=comp):
                return _metric_value(nominal[r], comp.metric) if r in nominal else float("nan")

            held = {b: _compare(comp.with_baseline(b), value) for b in baselines}
            numbers = ", ".join(f"{RUN_LABELS[r]} {_fmt(value(r))}" for r in present) + f" [{comp.unit}]"
            numbers += "; dissertation: " + ", ".join(
                f"{RUN_LABELS[c] if c != 'lqr' else 'LQR'} {_fmt(_table_value(comp.table, comp.metric, c))}" for c in CONTROLLERS)
            if all(ok for ok, _ in held.values()):
                claims.append(_claim(comp.text, VERDICTS[0], numbers))
            elif decide == "lqr_a2" and held["lqr_a2"][0]:
                claims.append(_claim(comp.text, VERDICTS[1], numbers, "with the Riccati LQR: " + "; ".join(held["lqr"][1])))
            else:
                physical = _floor_reason(comp, value, floor, present)
                if physical:
                    claims.append(_claim(comp.text, VERDICTS[2], numbers, physical))
                else:
                    claims.append(_claim(comp.text, VERDICTS[3], numbers, _measured_cause(
                        comp, value, held[decide][1], diagnostics, decide,
                        decide != "lqr" and "lqr" in held and held["lqr"][0])))
        for k in ("i_ssmpc", "ni_ssmpc"):
            rms = by[(k, "nominal")]["metrics"].get("position_rmse_m", np.nan)
            claims.append(_claim(f"{RUN_LABELS[k]} tracks the circle (position RMSE below 0.1 m)",
                                 VERDICTS[0] if rms < 0.1 else VERDICTS[3], f"RMSE {rms:.3g} m",
                                 "" if rms < 0.1 else "measured cause: the position RMSE is above 0.1 m"))
    else:
        claims.append(_claim("nominal runs completed", VERDICTS[3],
                             "; ".join(f"{RUN_LABELS[c]}: {by.get((c, 'nominal'), {}).get('status', 'missing')} "
                                       f"{by.get((c, 'nominal'), {}).get('reason', '')}" for c in RUNS),
                             "the protocol's nominal runs did not all complete"))
    protocol = [r for r in results if r["case"] in CASES]
    viol = {f"{RUN_LABELS.get(r['controller'], r['controller'])} {CASE_LABELS[r['case']]}":
            r["metrics"].get("input_violation_max", np.nan) for r in protocol}
    bad = [k for k, v in viol.items() if not v == 0]
    claims.append(_claim("no applied input leaves its bounds (all runs)", VERDICTS[0] if not bad else VERDICTS[3],
                         f"largest excursion {max(viol.values(), default=0.0):.3g} N or N·m over {len(viol)} runs",
                         "" if not bad else "measured cause: inputs outside their bounds in " + ", ".join(bad)))
    unc = [r for r in protocol if r["case"] != "nominal"]
    if unc:
        unbounded = [f"{RUN_LABELS.get(r['controller'], r['controller'])} {CASE_LABELS[r['case']]}: {r['status']} {r.get('reason', '')}"
                     for r in unc if r["status"] != "ok"]
        claims.append(_claim("all ±30 % runs stay bounded", VERDICTS[0] if not unbounded else VERDICTS[3],
                             f"{len(unc) - len(unbounded)} of {len(unc)} runs ok",
                             "" if not unbounded else "measured cause: " + "; ".join(unbounded)))
    return claims


def summary_line(claims: Sequence[Mapping[str, Any]]) -> str:
    """One line: how many claims ended in each of the four verdicts."""
    n = {v: sum(c["verdict"] == v for c in claims) for v in VERDICTS}
    return (f"Summary of {len(claims)} claims: {n[VERDICTS[0]]} reproduced, {n[VERDICTS[1]]} reproduced with the "
            f"dissertation's LQR, {n[VERDICTS[2]]} not reproducible on this model, {n[VERDICTS[3]]} differ.")


# ----------------------------------------------------------------------------- report
def run_label(controller: str, case: str) -> str:
    """A readable run name: "LQR (Appendix A.2), +30 % plant", "NI-SSMPC, diagnostic: …"."""
    if case in CASES:
        return f"{RUN_LABELS.get(controller, controller)}, {CASE_LABELS[case]} plant"
    return f"{RUN_LABELS.get(controller, controller)}, diagnostic `{case}`"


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


def protocol_context(overrides: Sequence[str] = (), duration: float = 100.0) -> list[tuple[str, str]]:
    """(what, value) rows describing the settings the runs used, read from the scenarios themselves."""
    i = _with_overrides(chapter5_scenario("i_ssmpc", 0.0, duration), list(overrides))
    ni = _with_overrides(chapter5_scenario("ni_ssmpc", 0.0, duration), list(overrides))
    c = i.controller
    bound = ("not enforced (`controller.integral_limit: none`)" if c.integral_limit == "none" else
             f"±{c.integral_bound:g} on the integral states (4.20–4.21), enforced as "
             + {"anti_windup": "an anti-windup clamp of the integrators", "qp_rows": "hard QP rows (literally (4.20))"}
             .get(c.integral_limit, c.integral_limit))
    return [
        ("plant", f"`{i.plant.model}` (the Chapter 2 model), actuator saturation "
                  f"[{i.actuators.thrust_min:g}, {i.actuators.thrust_max:g}] N, ±{i.actuators.torque_max:g} N·m"),
        ("protocol", f"circle (5.1–5.2), Table 4 steps, {duration:g} s per run, ±30 % on masses and inertias"),
        ("QP solver", c.qp_solver),
        ("sample time t_s", f"{c.sample_time * 1e3:g} ms"),
        ("prediction horizon N", f"{c.horizon}"),
        ("control horizon M", f"I-SSMPC {i.control_horizon()}, NI-SSMPC {ni.control_horizon()}"),
        ("terminal cost", {"lmi": "LMI (3.47)", "riccati": "LQR cost-to-go", "none": "L = Σ_ρ"}.get(c.terminal_cost,
                                                                                                      c.terminal_cost)),
        ("integral-bound reading", bound + " (the other reading is run as a diagnostic, see Diagnostics)"),
        ("weights", "Σ_ρ, Σ_λ of (4.43–4.45), converted from mN to SI (SEED_NOTES.md)"),
        ("LQR baselines", "Appendix A.2's printed gain (K = Keᵀ/1000, ũ = +K·x̃) and the Riccati gain of the weights"),
        ("package version", _package_version()),
        ("git commit", _git_commit()),
        ("date", datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")),
    ]


def _cell(v: float, fmt: str) -> str:
    return format(v, fmt) if math.isfinite(v) else "–"


def write_report(out_dir: pathlib.Path, results, mse, tv, claims, wall: float, jobs: int,
                 context: Sequence[tuple[str, str]] = (), floor: Mapping[str, float] | None = None) -> pathlib.Path:
    """report.md: context, the verdicts, runs, our Tables 5 and 6 beside the dissertation's, floor, diagnostics, figures."""
    duration = results[0]["duration"] if results else 0
    lines = ["# Chapter 5 reproduction", "",
             f"{len(results)} closed-loop runs of {duration:g} s; wall time {wall:.1f} s with {jobs} job(s).", "",
             "| setting | value |", "|---|---|"]
    lines += [f"| {k} | {v} |" for k, v in [*context, ("wall time", f"{wall:.1f} s ({jobs} job(s))")]]
    lines += ["", "## Verdicts on the qualitative claims of Sections 5.5 and 7", "",
              "Claims about \"the LQR\" are decided against the dissertation's own LQR (Appendix A.2's gain); the "
              "project's Riccati LQR is shown beside it. Values within 1 % are ties.", "",
              "| claim | verdict | numbers (nominal case) | reason |", "|---|---|---|---|"]
    for c in claims:
        lines.append(f"| {c['claim']} | **{c['verdict']}** | {c['numbers']} | {c['reason'] or '–'} |")
    lines += ["", summary_line(claims)]

    lines += ["", "## Runs", "", "| run | status | wall [s] | real-time factor | median QP solve [ms] | fallback steps |",
              "|---|---|---|---|---|---|"]
    for r in results:
        m = r["metrics"]
        rtf = r.get("simulated_s", 0) / r["wall_time_s"] if r.get("wall_time_s") else float("nan")
        solve = m.get("solve_time_median_s", float("nan")) * 1e3
        lines.append(f"| {run_label(r['controller'], r['case'])} | {r['status']} {r.get('reason', '')} | "
                     f"{r['wall_time_s']:.1f} | {rtf:.1f} | {_cell(solve, '.3g')} | {m.get('fallback_steps', 0)} |")

    def side_by_side(ours: pd.DataFrame, theirs: dict, units: dict, title: str, fmt: str) -> list[str]:
        head = ["LQR (A.2) ours", "LQR (Riccati) ours", "LQR diss.", "A.2 / diss."]
        for c in ("i_ssmpc", "ni_ssmpc"):
            head += [f"{RUN_LABELS[c]} ours", f"{RUN_LABELS[c]} diss.", "ratio"]
        out = ["", f"## {title} (nominal case)", "", "| | unit | " + " | ".join(head) + " |",
               "|---|---|" + "---|" * len(head)]
        for row in ours.index:
            def v(c, row=row):
                return float(ours.loc[row, f"{c}_nominal"]) if f"{c}_nominal" in ours else float("nan")
            d = theirs[row]
            cells = [_cell(v("lqr_a2"), fmt), _cell(v("lqr"), fmt), format(d["lqr"], fmt), _cell(v("lqr_a2") / d["lqr"], ".2f")]
            for c in ("i_ssmpc", "ni_ssmpc"):
                cells += [_cell(v(c), fmt), format(d[c], fmt), _cell(v(c) / d[c], ".2f")]
            out.append(f"| {_SYMBOL[row]} | {units[row]} | " + " | ".join(cells) + " |")
        return out

    lines += side_by_side(tv, TABLE_5, TV_UNITS, "Table 5: total variation of the inputs", ".4g")
    lines += ["", "TV = Σ_k |u(k+1) − u(k)| over the 12 ms control samples. The dissertation does not state the unit "
              "of Table 5; its model works in mN, and the ratios here (about 1 for the MPCs and the A.2 LQR on f_r, "
              "f_l) say its table is in N and N·m."]
    lines += side_by_side(mse, TABLE_6, MSE_UNITS, "Table 6: MSE of the error states", ".3g")
    if floor:
        lines += ["", "## The static floor of the angle MSEs", "",
                  "Where any controller that holds x, y, z and ψ must settle under the Table 4 forces: "
                  "B(q)u + F_ext = G(q), ten equations in φ, θ, α_r, α_l, γ₁, γ₂ and the four inputs. "
                  "The floor is the time average of (settled − hover equilibrium)² over the run; transients add to it.",
                  "", "| | unit | static floor | " + " | ".join(f"{RUN_LABELS[c]} ours" for c in RUNS)
                  + " | " + " | ".join(f"{RUN_LABELS[c] if c != 'lqr' else 'LQR'} diss." for c in CONTROLLERS) + " |",
                  "|---|---|---|" + "---|" * (len(RUNS) + len(CONTROLLERS))]
        def flagged(v: float, f: float) -> str:
            return _cell(v, ".4f") + (" (below)" if math.isfinite(v) and v < f * (1 - TIE) else "")

        for s, f in floor.items():
            ours = [flagged(float(mse.loc[s, f"{c}_nominal"]) if f"{c}_nominal" in mse else float("nan"), f) for c in RUNS]
            lines.append(f"| {_SYMBOL[s]} | rad² | {f:.4f} | " + " | ".join(ours) + " | "
                         + " | ".join(flagged(TABLE_6[s][c], f) for c in CONTROLLERS) + " |")
        below = [f"{_SYMBOL[s]} ({', '.join(RUN_LABELS[c] if c != 'lqr' else 'LQR' for c in CONTROLLERS if TABLE_6[s][c] < f * (1 - TIE))})"
                 for s, f in floor.items() if any(TABLE_6[s][c] < f * (1 - TIE) for c in CONTROLLERS)]
        lines += ["", "\"(below)\": more than 1 % under the floor, which a controller that settles on this model "
                  "cannot reach (transients can lower an MSE only by brief overshoots towards the reference). "
                  + (f"Table 6 is below it on {', '.join(below)}: the dissertation's plant did not settle where "
                     "this one does." if below else "")]

    def readable(frame: pd.DataFrame, units: dict, fmt: str) -> str:
        cols = list(frame.columns)
        names = [f"{RUN_LABELS.get(run, run)}, {CASE_LABELS.get(case, case)}" for run, case in (c.rsplit("_", 1) for c in cols)]
        out = ["| | unit | " + " | ".join(names) + " |", "|---|---|" + "---|" * len(cols)]
        for row in frame.index:
            out.append(f"| {_SYMBOL[row]} | {units[row]} | " + " | ".join(_cell(float(frame.loc[row, c]), fmt) for c in cols) + " |")
        return "\n".join(out)

    lines += ["", "## Uncertainty cases (±30 % on masses and inertias of the simulated plant)", "",
              "MSE of the error states:", "", readable(mse, MSE_UNITS, ".3g"), "",
              "Total variation of the inputs:", "", readable(tv, TV_UNITS, ".4g")]
    diag = [r for r in results if r["case"] not in CASES]
    if diag:
        words = {label: w for label, (_, _, w) in diagnostic_runs().items()}
        base = [r for r in results if r["case"] == "nominal" and r["controller"] in RUNS]
        keys = ("mse_x", "mse_y", "mse_z", "tv_f_r", "tv_f_l", "tv_tau_r", "tv_tau_l")
        lines += ["", "## Diagnostics (nominal case): what changes the MPC results", "",
                  "| run | what changes | MSE x [m²] | MSE y [m²] | MSE z [m²] | TV f_r [N] | TV f_l [N] | TV τ_r [N·m] | TV τ_l [N·m] |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for r in sorted(base, key=lambda r: RUNS.index(r["controller"])) + diag:
            m = r["metrics"]
            what = "the protocol's run" if r["case"] in CASES else words.get(r["case"], r["case"])
            lines.append(f"| {run_label(r['controller'], r['case'])} | {what} | "
                         + " | ".join(_cell(m.get(k, float("nan")), ".3g") for k in keys) + " |")
    figs = sorted(p.name for p in (out_dir / "figures").glob("*.png")) if (out_dir / "figures").exists() else []
    if figs:
        lines += ["", "## Figures", ""]

        order = {**{name: (i, words) for i, (name, (words, _, _)) in enumerate(GROUPS.items())},
                 "path3d": (len(GROUPS), "3-D path, axes equally scaled")}

        def section(prefix: str) -> list[str]:
            mine = [(order[f[len(prefix):-4]], f) for f in figs if f.startswith(prefix) and f[len(prefix):-4] in order]
            return [f"![{words}](figures/{f})" for (_, words), f in sorted(mine)]

        if section("nominal_"):
            lines += ["### Nominal case: the four controllers", ""] + section("nominal_") + [""]
        for run in RUNS:
            if section(f"uncertainty_{run}_"):
                lines += [f"### {RUN_LABELS[run]} under ±30 % uncertainty", ""] + section(f"uncertainty_{run}_") + [""]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def figure_tasks(out_dir: pathlib.Path, results: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One plain task per figure (Figures 9–20 style): the four controllers together (nominal) and each
    controller across ±30 % — run labels → saved time series, the group, names and titles."""
    frames = {(r["controller"], r["case"]): r["frame"] for r in results if r.get("frame")}
    fig_dir = str(out_dir / "figures")
    tasks = []
    nominal = {RUN_LABELS[c]: frames[(c, "nominal")] for c in RUNS if (c, "nominal") in frames}
    if nominal:
        for group in (*DEFAULT_GROUPS, "inputs_detail", "path3d"):
            tasks.append({"runs": nominal, "dir": fig_dir, "prefix": "nominal", "title": "Nominal case",
                          "group": group, "settled": True})
    for c in RUNS:
        runs = {CASE_LABELS[k]: frames[(c, k)] for k in CASES if (c, k) in frames}
        if len(runs) > 1:
            for group in ("tracking_errors", "attitude", "rotors_load", "inputs"):
                tasks.append({"runs": runs, "dir": fig_dir, "prefix": f"uncertainty_{c}", "group": group,
                              "title": f"{RUN_LABELS[c]}, ±30 % on masses and inertias", "settled": False})
    return tasks


def ready_figure_tasks(out_dir: pathlib.Path, results: list[dict[str, Any]], expected: set[tuple[str, str]],
                       submitted: set[tuple[str, str]]) -> list[dict[str, Any]]:
    """The tasks of :func:`figure_tasks` not in ``submitted`` (their (prefix, group); updated) whose runs have
    all finished: the nominal figures once every expected nominal run is in ``results``, a controller's ±30 %
    figures once its three cases are."""
    finished = {(r["controller"], r["case"]) for r in results}
    needs = {"nominal": {(c, "nominal") for c in RUNS}} | {f"uncertainty_{c}": {(c, k) for k in CASES} for c in RUNS}
    tasks = []
    for task in figure_tasks(out_dir, results):
        key = (task["prefix"], task["group"])
        if key not in submitted and (needs.get(task["prefix"], set()) & expected) <= finished:
            submitted.add(key)
            tasks.append(task)
    return tasks


def render_figure(task: dict[str, Any]) -> list[str]:
    """Worker: one figure of :func:`figure_tasks` from the saved time series; returns the PNG paths."""
    import pyarrow.parquet as pq

    from tiltrotor_drake.experiments.plotting import save_run_figures  # matplotlib: only where figures are drawn

    wanted = figure_columns(task["group"])  # a fifth of each saved run: a read costs a quarter

    def read(path: str) -> pd.DataFrame:
        return pd.read_parquet(path, columns=[c for c in pq.read_schema(path).names if c in wanted])

    runs = {label: read(path) for label, path in task["runs"].items()}
    settled = settled_curve(next(iter(runs.values()))) if task["settled"] else None
    path3d = task["group"] == "path3d"
    paths = save_run_figures(runs, task["dir"], prefix=task["prefix"], title=task["title"], settled=settled,
                             groups=() if path3d else (task["group"],), path3d=path3d)
    return [str(p) for p in paths]


def write_figures(out_dir: pathlib.Path, results: list[dict[str, Any]],
                  pool: concurrent.futures.Executor | None = None) -> list[str]:
    """Write every figure of :func:`figure_tasks`, on ``pool``'s workers when given (they run in parallel)."""
    tasks = figure_tasks(out_dir, results)
    done = pool.map(render_figure, tasks) if pool is not None else map(render_figure, tasks)
    return [p for paths in done for p in paths]


def cli_main(argv: list[str] | None = None) -> int:
    """``tiltrotor reproduce [--out DIR] [--jobs N] [--qp-solver NAME] [--duration S] [--no-diagnostics]``."""
    parser = ArgumentParser(
        prog="tiltrotor reproduce", description=__doc__.splitlines()[0].replace("``", ""),
        epilog="Exit status 0 means the protocol ran (every run completed and the report was written), not that "
               "every claim held: read the verdicts (the last line counts them). Exit status 1: a run failed; "
               "2: bad arguments.")
    parser.add_argument("--out", default=None, help="output directory (default: a new temporary directory)")
    parser.add_argument("--jobs", type=positive_int, default=2, help="runs in parallel (default 2)")
    parser.add_argument("--qp-solver", default=None, help="MPC QP backend: clarabel (default), osqp, daqp")
    parser.add_argument("--duration", type=positive_float, default=100.0, help="simulated seconds per run (default 100)")
    parser.add_argument("--diagnostics", action=argparse.BooleanOptionalAction, default=True,
                        help="also run the nominal MPC variants that measure why a claim differs "
                             "(integral bound, terminal weight, move blocking; default on)")
    parser.add_argument("--no-figures", action="store_true", help="do not write the PNG figures")
    parser.add_argument("--no-progress", action="store_true", help="do not show the progress bar")
    args = parser.parse_args(argv)
    overrides = []
    if args.qp_solver:
        _parse_enum(QpBackend, args.qp_solver, "--qp-solver")
        overrides.append(f"controller.qp_solver={args.qp_solver}")
    if args.out:
        check_output_dir(args.out)
    out_dir = pathlib.Path(args.out) if args.out else pathlib.Path(tempfile.mkdtemp(prefix="tiltrotor_reproduce_"))
    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    pool = worker_pool(args.jobs)  # the runs' workers also draw the figures
    try:
        # A figure is queued as soon as its runs are done, so that the workers draw while the last runs finish.
        figures, submitted, arrived = [], set(), []
        expected = {(c, k) for k in CASES for c in RUNS}

        def start_figures(result: dict[str, Any]) -> None:
            arrived.append(result)
            if pool is not None and not args.no_figures:
                figures.extend(pool.submit(render_figure, t)
                               for t in ready_figure_tasks(out_dir, arrived, expected, submitted))

        floor_task = pool.submit(protocol_floor, args.duration) if pool is not None else None
        results = run_protocol(out_dir, jobs=args.jobs, duration=args.duration, overrides=overrides,
                               progress=not args.no_progress, diagnostics=args.diagnostics, pool=pool,
                               on_result=start_figures)
        if not args.no_figures:
            if pool is not None:
                figures.extend(pool.submit(render_figure, t)
                               for t in ready_figure_tasks(out_dir, results, set(), submitted))
            else:
                write_figures(out_dir, results)
        floor = floor_task.result() if floor_task is not None else protocol_floor(args.duration)
        mse, tv = tables(results)
        mse.to_csv(out_dir / "mse.csv")
        tv.to_csv(out_dir / "tv.csv")
        claims = check_claims(results, mse, tv, floor)
        for future in figures:
            future.result()
    finally:
        if pool is not None:
            pool.shutdown()
    wall = time.perf_counter() - t0
    report = write_report(out_dir, results, mse, tv, claims, wall, args.jobs,
                          protocol_context(overrides, args.duration), floor)
    (out_dir / "runs.json").write_text(json.dumps([{k: v for k, v in r.items() if k != "metrics"} | {"metrics": r["metrics"]}
                                                   for r in results], indent=2, default=float))
    failed = [r for r in results if r["status"] == "failed"]
    print(f"Chapter 5 protocol: {len(results)} runs in {wall:.1f} s ({len(failed)} failed); report: {report}")
    width = max(len(v) for v in VERDICTS)
    for c in claims:
        print(f"  {c['verdict']:<{width}}  {c['claim']}: {c['numbers']}")
        if c["verdict"] in VERDICTS[2:] and c["reason"]:
            print(f"  {'':<{width}}    why: {c['reason'].split('. ')[0]}.")
    print(summary_line(claims))
    return 0 if not failed else 1
