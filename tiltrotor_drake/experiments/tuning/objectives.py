"""A trial's score: its objectives and its constraints, from the rows of the cases it flew.

Each case of the set is flown by every tuned MPC and once by the LQR of the same weights and
governor (the MPC's own fallback). A row is a :func:`~tiltrotor_drake.experiments.sweep.run_case`
row: ``status``, ``simulated_s`` and the run's metrics as ``m:<name>``.

* Objectives (minimized; means over the MPC runs that flew): :data:`~.spec.OBJECTIVES`.
* Constraints (Optuna's convention, feasible when every value is <= 0):
  ``failed_cases``, the number of MPC runs that did not fly (status other than ``ok``), and
  ``lqr_excess`` [m], the largest ``RMSE_MPC − (1 + lqr_tolerance)·RMSE_LQR`` over the cases that
  both flew (0 when there is none).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

#: The constraint values of a trial, in the order Optuna receives them.
CONSTRAINTS = ("failed_cases", "lqr_excess")
_TV = (("m:tv_f_r", "thrust"), ("m:tv_f_l", "thrust"), ("m:tv_tau_r", "torque"), ("m:tv_tau_l", "torque"))


def case_objectives(row: dict[str, Any], ranges: dict[str, float]) -> dict[str, float]:
    """The objectives of one flown run: ``position_rmse`` [m], ``input_tv`` [1/s] (each input's total variation
    over its actuator range ``ranges['thrust']`` [N] or ``ranges['torque']`` [N·m], summed, per simulated
    second), ``load_swing`` [rad]."""
    duration = float(row.get("simulated_s") or math.nan)
    tv = sum(float(row[key]) / ranges[group] for key, group in _TV)
    return {"position_rmse": float(row["m:position_rmse_m"]), "input_tv": tv / duration,
            "load_swing": float(row["m:max_load_swing_rad"])}


@dataclass
class Score:
    """What a trial scored: ``values`` (one per objective), ``constraints`` (:data:`CONSTRAINTS`), ``cases``
    (one dict per MPC run: label, controller, status, reason, the run's objectives and the LQR's RMSE)."""

    values: list[float]
    constraints: list[float]
    cases: list[dict[str, Any]] = field(default_factory=list)

    @property
    def feasible(self) -> bool:
        return all(c <= 0.0 for c in self.constraints)


def score(objectives: list[str], runs: list[dict[str, Any]], lqr: dict[str, dict[str, Any]],
          ranges: dict[str, dict[str, float]], lqr_tolerance: float = 0.0) -> Score:
    """The :class:`Score` of a trial.

    ``runs``: one ``{"label", "controller", "row"}`` per MPC run; ``lqr``: case label → the LQR's row;
    ``ranges``: case label → the actuator ranges of :func:`case_objectives`. An objective with no
    flown run is ``inf`` (the trial is then infeasible anyway).
    """
    flown: list[dict[str, float]] = []
    cases: list[dict[str, Any]] = []
    failed, margins = 0, []
    for run in runs:
        row, label = run["row"], run["label"]
        entry: dict[str, Any] = {"label": label, "controller": run["controller"], "status": row.get("status"),
                                 "reason": row.get("reason")}
        reference = lqr.get(label, {})
        lqr_rmse = float(reference["m:position_rmse_m"]) if reference.get("status") == "ok" else math.nan
        entry["lqr_position_rmse"] = lqr_rmse
        if row.get("status") == "ok":
            values = case_objectives(row, ranges[label])
            entry.update(values)
            flown.append(values)
            if math.isfinite(lqr_rmse):
                margins.append(values["position_rmse"] - (1.0 + lqr_tolerance) * lqr_rmse)
        else:
            failed += 1
        cases.append(entry)
    means = [sum(v[name] for v in flown) / len(flown) if flown else math.inf for name in objectives]
    return Score(values=means, constraints=[float(failed), max(margins, default=0.0)], cases=cases)
