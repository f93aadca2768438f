"""Performance indices computed from a run's DataFrame alone (Tables 5 and 6 and more).

Column contract (``simulate.Results.frame``): ``time``; the 20 states by name
(``x`` … ``gamma_2_dot``); the references ``<coordinate>_ref`` for the 10 coordinates
(and ``<coordinate>_dot_ref``); the applied inputs ``f_r, f_l, tau_r, tau_l`` (after
saturation) and the commanded ones ``<input>_cmd``; optional controller log columns
``solve_time_s``, ``fallback_level``, ``qp_status``, ``relaxed_rows``; the rod's force along the cable
``cable_tension`` [N] (positive: tension), added by ``run_scenario``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from tiltrotor_drake.control.heading import wrap_angle
from tiltrotor_drake.control.qp import QpStatus
from tiltrotor_drake.model.params import COORDINATE_NAMES, INPUT_NAMES

#: State box of Section 4.3.4 (Table 3 with its columns un-swapped), by coordinate name.
STATE_BOX: dict[str, tuple[float, float]] = {
    "x": (-4.0, 4.0), "y": (-4.0, 4.0), "z": (0.0, 5.5),
    **{a: (-0.5236, 0.5236) for a in COORDINATE_NAMES[3:]},
    **{f"{c}_dot": (-3.0, 3.0) for c in COORDINATE_NAMES},
}


#: A cable tension at or below this counts as zero [N]: a free fall (thrust cut to zero) carries 0 up to roundoff,
#: ~1e-9 N either side, and a real cable is slack there.
CABLE_SLACK_TENSION_N = 1e-6

#: First QpStatus code of a failed solve (below it: OPTIMAL and INACCURATE, which Drake also reports as a success).
_QP_FAILED = int(QpStatus.INFEASIBLE)


@dataclass(frozen=True)
class InputBounds:
    """Actuator bounds [N, N·m] used to count input violations."""

    thrust_min: float = 0.0
    thrust_max: float = 17.0
    torque_max: float = 2.0

    def lower(self) -> np.ndarray:
        return np.array([self.thrust_min, self.thrust_min, -self.torque_max, -self.torque_max])

    def upper(self) -> np.ndarray:
        return np.array([self.thrust_max, self.thrust_max, self.torque_max, self.torque_max])


def mse(frame: pd.DataFrame) -> dict[str, float]:
    """MSE of each of the 10 position-level error states q − q_r over the run (Table 6).

    The heading error ψ − ψ_r is wrapped to (−π, π] first, as the controllers see it: ψ and ψ + 2πk are
    the same heading (a vehicle that turns the short way onto a reference 2π away tracks it exactly).
    """
    out = {}
    for c in COORDINATE_NAMES:
        error = frame[c].to_numpy() - frame[f"{c}_ref"].to_numpy()
        if c == "psi":
            error = wrap_angle(error)
        out[c] = float(np.mean(error**2))
    return out


def total_variation(frame: pd.DataFrame) -> dict[str, float]:
    """TV = Σ_k |u(k+1) − u(k)| of each applied input, on the logged samples (Table 5)."""
    return {u: float(np.abs(np.diff(frame[u].to_numpy())).sum()) for u in INPUT_NAMES}


def input_violations(frame: pd.DataFrame, bounds: InputBounds = InputBounds(), tol: float = 1e-9) -> dict[str, float]:
    """Largest excursion of the applied inputs outside their bounds (0 when respected) and the count."""
    u = frame[list(INPUT_NAMES)].to_numpy()
    excess = np.maximum(u - bounds.upper() - tol, 0.0) + np.maximum(bounds.lower() - u - tol, 0.0)
    return {"input_violation_max": float(excess.max(initial=0.0)), "input_violation_count": int((excess > 0).sum())}


def commanded_input_violations(frame: pd.DataFrame, bounds: InputBounds = InputBounds(),
                               tol: float = 1e-9) -> dict[str, float]:
    """The commanded inputs (``<input>_cmd``, before the saturation) beyond the actuator bounds.

    The applied inputs never leave their bounds when the saturation clips (:func:`input_violations` is then 0);
    these say how often and how far the controller asked for more: ``commanded_violation_count`` (samples ×
    inputs beyond a bound), ``commanded_violation_max`` (largest excess) and, per input,
    ``commanded_violation_count_<input>`` and ``commanded_extreme_<input>`` (the commanded value furthest
    beyond its bound, 0 when none is). Empty for a frame without the commanded columns.
    """
    columns = [f"{u}_cmd" for u in INPUT_NAMES]
    if not all(c in frame for c in columns):
        return {}
    u = frame[columns].to_numpy(dtype=float)
    excess = np.maximum(u - bounds.upper() - tol, 0.0) + np.maximum(bounds.lower() - u - tol, 0.0)
    beyond = excess > 0
    out: dict[str, float] = {"commanded_violation_max": float(excess.max(initial=0.0)),
                             "commanded_violation_count": int(beyond.sum())}
    for i, name in enumerate(INPUT_NAMES):
        out[f"commanded_violation_count_{name}"] = int(beyond[:, i].sum())
        out[f"commanded_extreme_{name}"] = float(u[np.argmax(excess[:, i]), i]) if beyond[:, i].any() else 0.0
    return out


def state_violations(frame: pd.DataFrame, tol: float = 1e-9) -> dict[str, float]:
    """Samples where a state leaves the Section 4.3.4 box, and the largest excursion."""
    count, worst = 0, 0.0
    for name, (lo, hi) in STATE_BOX.items():
        v = frame[name].to_numpy()
        ex = np.maximum(v - hi - tol, 0.0) + np.maximum(lo - v - tol, 0.0)
        count += int((ex > 0).sum())
        worst = max(worst, float(ex.max(initial=0.0)))
    return {"state_violation_count": count, "state_violation_max": worst}


def load_swing(frame: pd.DataFrame) -> dict[str, float]:
    """Largest load swing: angle of the rod from its reference, and from the vertical of B [rad]."""
    e1 = frame["gamma_1"].to_numpy() - frame["gamma_1_ref"].to_numpy()
    e2 = frame["gamma_2"].to_numpy() - frame["gamma_2_ref"].to_numpy()
    g1, g2 = frame["gamma_1"].to_numpy(), frame["gamma_2"].to_numpy()
    return {
        "max_load_swing_rad": float(np.sqrt(e1**2 + e2**2).max(initial=0.0)),
        "max_load_angle_rad": float(np.arccos(np.clip(np.cos(g1) * np.cos(g2), -1, 1)).max(initial=0.0)),
    }


def final_error(frame: pd.DataFrame) -> dict[str, float]:
    """Distance from the reference position [m] and wrapped heading error [rad] at the last sample."""
    if not len(frame):
        return {}
    last = frame.iloc[-1]
    d = math.sqrt(sum((last[c] - last[f"{c}_ref"]) ** 2 for c in ("x", "y", "z")))
    dpsi = math.remainder(last["psi"] - last["psi_ref"], 2.0 * math.pi)
    return {"final_position_error_m": float(d), "final_heading_error_rad": abs(float(dpsi))}


def solver_stats(frame: pd.DataFrame) -> dict[str, float]:
    """Median / p95 solve time [s], QP failures, fallback counts and the logged samples whose QP relaxed a state
    constraint (``relaxed_constraint_samples``; the most rows in one sample, ``relaxed_constraint_rows_max``), if the
    controller logged them."""
    out: dict[str, float] = {}
    if "solve_time_s" in frame:
        t = frame["solve_time_s"].dropna().to_numpy()
        if len(t):
            out["solve_time_median_s"] = float(np.median(t))
            out["solve_time_p95_s"] = float(np.percentile(t, 95))
    if "fallback_level" in frame:
        levels = frame["fallback_level"].dropna().to_numpy().astype(int)
        out["fallback_steps"] = int((levels > 0).sum())
        for level in range(1, 4):
            out[f"fallback_level_{level}_steps"] = int((levels == level).sum())
    if "relaxed_rows" in frame:  # state-constraint rows not held as declared (widened to the fallback, or slack)
        relaxed = frame["relaxed_rows"].dropna().to_numpy()
        out["relaxed_constraint_samples"] = int((relaxed > 0).sum())
        out["relaxed_constraint_rows_max"] = int(relaxed.max(initial=0))
    if "qp_status" in frame:  # the controller's log (control.qp.QpStatus): 0 optimal, 1 inaccurate, ≥ 2 failed
        status = frame["qp_status"].dropna().to_numpy().astype(int)
        out["qp_failures"] = int((status >= _QP_FAILED).sum())
    return out


def cable_metrics(frame: pd.DataFrame) -> dict[str, float]:
    """The smallest force along the load's cable over the run, ``min_cable_tension_n`` [N], and ``cable_slack``:
    whether it reached zero or below (:data:`CABLE_SLACK_TENSION_N`; a real cable would go slack), if the frame has
    ``cable_tension``."""
    if "cable_tension" not in frame:
        return {}
    tension = frame["cable_tension"].to_numpy(dtype=float)
    tension = tension[np.isfinite(tension)]
    if not len(tension):
        return {}
    smallest = float(tension.min())
    return {"min_cable_tension_n": smallest, "cable_slack": bool(smallest <= CABLE_SLACK_TENSION_N)}


def cable_slack_warning(frame: pd.DataFrame) -> str | None:
    """One line saying when the cable would first go slack (``cable_tension`` ≤ :data:`CABLE_SLACK_TENSION_N`) and
    how far, or None."""
    if "cable_tension" not in frame:
        return None
    tension = frame["cable_tension"].to_numpy(dtype=float)
    slack = np.flatnonzero(tension <= CABLE_SLACK_TENSION_N)  # NaN compares False
    if not len(slack):
        return None
    times, first, worst = frame["time"].to_numpy(), slack[0], int(np.nanargmin(tension))
    return (f"the cable would go slack at t = {times[first]:.3f} s: tension {tension[first]:.3g} N "
            f"(smallest {tension[worst]:.3g} N at t = {times[worst]:.3f} s)")


def compute_metrics(frame: pd.DataFrame, bounds: InputBounds = InputBounds()) -> dict[str, float]:
    """All indices as one flat dict: ``mse_<coordinate>``, ``tv_<input>``, violations, swing, solver, cable."""
    out: dict[str, float] = {}
    out.update({f"mse_{k}": v for k, v in mse(frame).items()})
    out.update({f"tv_{k}": v for k, v in total_variation(frame).items()})
    out.update(input_violations(frame, bounds))
    out.update(commanded_input_violations(frame, bounds))
    out.update(state_violations(frame))
    out.update(load_swing(frame))
    out.update(final_error(frame))
    out.update(solver_stats(frame))
    out.update(cable_metrics(frame))
    out["duration_s"] = float(frame["time"].iloc[-1] - frame["time"].iloc[0]) if len(frame) else 0.0
    out["position_rmse_m"] = math.sqrt(sum(out[f"mse_{c}"] for c in ("x", "y", "z")))
    return out
