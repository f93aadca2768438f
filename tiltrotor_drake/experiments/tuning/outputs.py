"""What a tuning study writes: ``trials.parquet``, ``pareto.png`` and ``best.yaml``.

* ``trials.parquet``: one row per trial — ``number``, ``state``, ``baseline`` (the dissertation's
  design), the parameters (``weights.<group>``, ``horizon``, ``control_horizon``, ``governor.<bound>``),
  one column per objective, the constraints (``failed_cases``, ``lqr_excess``), ``feasible``,
  ``pareto`` (on the front of the feasible trials), ``best``, ``wall_time_s`` and ``cases`` (each
  run's status and objectives, JSON).
* ``pareto.png``: the first two objectives of every finished trial (feasible, infeasible), the
  front, the baseline and the best trial.
* ``best.yaml``: the first case's scenario flown by the first tuned controller with the best
  design (``tiltrotor run DIR/best.yaml``). The best trial is the front's *knee* (the feasible Pareto
  trial nearest the ideal point, each objective scaled to the front's range) or the front's
  best in the objective that ``best`` names.
"""

from __future__ import annotations

import json
import math
import pathlib
from collections.abc import Callable
from typing import Any

import numpy as np
import pandas as pd
import yaml

from tiltrotor_drake.experiments.tuning.objectives import CONSTRAINTS
from tiltrotor_drake.experiments.tuning.spec import OBJECTIVE_LABELS, Case, TuningSpec, trial_scenario

TRIALS = "trials.parquet"
PARETO = "pareto.png"
BEST = "best.yaml"


def trials_frame(study, spec: TuningSpec) -> pd.DataFrame:
    """The trials of ``study`` as a table (columns: the module docstring's)."""
    rows = []
    for t in study.get_trials(deepcopy=False):
        row: dict[str, Any] = {"number": t.number, "state": t.state.name, "baseline": bool(t.user_attrs.get("baseline")),
                               "interrupted": bool(t.user_attrs.get("interrupted"))}
        row.update(t.params)
        values = t.values if t.values is not None else [math.nan] * len(spec.objectives)
        row.update(dict(zip(spec.objectives, map(float, values))))
        constraints = t.constraints
        row.update({name: float(constraints.get(name, math.nan)) for name in CONSTRAINTS})
        row["feasible"] = t.state.name == "COMPLETE" and bool(constraints) and all(c <= 0 for c in constraints.values())
        row["wall_time_s"] = float(t.user_attrs.get("wall_time_s", math.nan))
        row["cases"] = json.dumps(t.user_attrs.get("cases", []), default=float)
        rows.append(row)
    frame = pd.DataFrame(rows)
    if frame.empty:
        return frame
    frame["pareto"] = pareto_mask(frame, spec.objectives)
    frame["best"] = False
    best = best_trial(frame, spec)
    if best is not None:
        frame.loc[frame["number"] == best, "best"] = True
    return frame


def pareto_mask(frame: pd.DataFrame, objectives: list[str]) -> np.ndarray:
    """True for the feasible trials no other feasible trial dominates (all objectives minimized)."""
    values = frame[objectives].to_numpy(dtype=float)
    ok = frame["feasible"].to_numpy(dtype=bool) & np.isfinite(values).all(axis=1)
    mask = np.zeros(len(frame), dtype=bool)
    for i in np.flatnonzero(ok):
        others = values[ok]
        dominated = ((others <= values[i]).all(axis=1) & (others < values[i]).any(axis=1)).any()
        mask[i] = not dominated
    return mask


def best_trial(frame: pd.DataFrame, spec: TuningSpec) -> int | None:
    """The number of the best trial (the module docstring's rule), or None without a feasible trial."""
    front = frame[frame["pareto"]]
    if front.empty:
        return None
    if spec.best != "knee":
        return int(front.sort_values([spec.best, "number"]).iloc[0]["number"])
    values = front[spec.objectives].to_numpy(dtype=float)
    low, span = values.min(axis=0), np.ptp(values, axis=0)
    scaled = (values - low) / np.where(span > 0, span, 1.0)
    return int(front.iloc[int(np.argmin(np.linalg.norm(scaled, axis=1)))]["number"])


def best_scenario(spec: TuningSpec, cases: list[Case], design: dict[str, Any], number: int) -> dict[str, Any]:
    """The scenario of ``best.yaml``: the first case by the first tuned controller with ``design``."""
    scenario = trial_scenario(cases[0], spec.controllers[0], design)
    scenario["name"] = f"{spec.name}_best"
    shown = ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in design.items())
    scenario["description"] = f"tiltrotor tune {spec.name}: trial {number} ({shown}) on case {cases[0].label!r}"
    return scenario


def write_pareto(frame: pd.DataFrame, spec: TuningSpec, path: pathlib.Path) -> None:
    """``pareto.png``: the first two objectives (or the first against the trial number when there is one)."""
    from matplotlib.figure import Figure  # heavy: only for the figure

    done = frame[np.isfinite(frame[spec.objectives].to_numpy(dtype=float)).all(axis=1)]
    x_name, y_name = (spec.objectives[0], spec.objectives[1]) if len(spec.objectives) > 1 else ("number", spec.objectives[0])
    fig = Figure(figsize=(6.4, 4.6))
    ax = fig.subplots()
    groups = ((done[~done["feasible"]], dict(c="0.65", marker="x", label="infeasible")),
              (done[done["feasible"] & ~done["pareto"]], dict(c="tab:blue", marker="o", alpha=0.5, label="feasible")))
    for part, style in groups:
        if len(part):
            ax.scatter(part[x_name], part[y_name], s=28, **style)
    front = done[done["pareto"]].sort_values(x_name)
    if len(front):
        ax.step(front[x_name], front[y_name], where="post", c="tab:red", lw=1.0)
        ax.scatter(front[x_name], front[y_name], c="tab:red", s=36, label="Pareto front", zorder=3)
    for mask, style in ((done["baseline"], dict(marker="s", s=110, facecolors="none", edgecolors="k",
                                               label="dissertation's design")),
                        (done["best"], dict(marker="*", s=220, c="gold", edgecolors="k", label="best.yaml"))):
        if mask.any():
            ax.scatter(done.loc[mask, x_name], done.loc[mask, y_name], zorder=4, **style)
    ax.set_xlabel(OBJECTIVE_LABELS.get(x_name, "trial"))
    ax.set_ylabel(OBJECTIVE_LABELS[y_name])
    ax.set_title(f"{spec.name}: {int((frame['state'] == 'COMPLETE').sum())} trials, {int(frame['feasible'].sum())} feasible")
    ax.grid(True, alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def write_outputs(study, spec: TuningSpec, cases: list[Case], out: pathlib.Path,
                  report: Callable[[str], None] = lambda line: None) -> pd.DataFrame:
    """Write ``trials.parquet``, ``pareto.png`` and (with a feasible trial) ``best.yaml`` into ``out``."""
    frame = trials_frame(study, spec)
    if frame.empty:
        return frame
    frame.to_parquet(out / TRIALS, index=False)
    write_pareto(frame, spec, out / PARETO)
    best = frame[frame["best"]]
    if best.empty:
        (out / BEST).unlink(missing_ok=True)
        report(f"no feasible trial among {len(frame)}: no {BEST}")
        return frame
    number = int(best.iloc[0]["number"])
    design = dict(next(t for t in study.get_trials(deepcopy=False) if t.number == number).params)
    (out / BEST).write_text(yaml.safe_dump(best_scenario(spec, cases, design, number), sort_keys=False))
    values = ", ".join(f"{n} {best.iloc[0][n]:.4g}" for n in spec.objectives)
    report(f"best: trial {number} ({values}); {int(frame['pareto'].sum())} on the front; {out / BEST}")
    return frame
