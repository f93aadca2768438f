"""The text ``tiltrotor bench`` prints: every figure, and beside a target the target and the ratio."""

from __future__ import annotations

from tiltrotor_drake.bench.mpc import MPC_STEP_P95_TARGET_US, MPC_STEP_RATIO_TARGET
from tiltrotor_drake.bench.sweep import SWEEP_TARGET_CASES_PER_MIN


def targets(section: str, values: dict) -> dict[str, tuple[str, float]]:
    """The targets of a section's figures: key → ("<=" or ">=", target value)."""
    out: dict[str, tuple[str, float]] = {}
    if section == "mpc":
        for kind in ("incremental", "nonincremental"):
            key = f"mpc_step_{kind}_daqp"
            out[f"{key}_ratio_to_raw_daqp"] = ("<=", MPC_STEP_RATIO_TARGET)
            out[f"{key}_constrained_ratio_to_raw_daqp"] = ("<=", MPC_STEP_RATIO_TARGET)
            out[f"{key}_p95_us"] = ("<=", MPC_STEP_P95_TARGET_US)
        if "closed_loop_nonincremental_daqp_target_s" in values:
            out["closed_loop_nonincremental_daqp_wall_s"] = ("<=", values["closed_loop_nonincremental_daqp_target_s"])
    if section == "sweep":
        out["sweep_2_workers_cases_per_min"] = (">=", SWEEP_TARGET_CASES_PER_MIN)
    if section == "reproduce" and "reproduce_target_s" in values:
        out["reproduce_wall_s"] = ("<=", values["reproduce_target_s"])
    return out


def format_results(results: dict[str, dict]) -> str:
    """The text ``tiltrotor bench`` prints: every figure, and beside a target the target and the ratio."""
    lines = []
    for section, values in results.items():
        lines.append(f"[{section}]")
        goals = targets(section, values)
        for key, value in values.items():
            shown = f"{value:.4g}" if isinstance(value, float) else str(value)
            if key in goals and isinstance(value, float):
                sense, goal = goals[key]
                met = value <= goal if sense == "<=" else value >= goal
                shown += f"   (target {sense} {goal:.4g}: ratio {value / goal:.2f}, {'met' if met else 'NOT met'})"
            lines.append(f"  {key:48s} {shown}")
    return "\n".join(lines)
