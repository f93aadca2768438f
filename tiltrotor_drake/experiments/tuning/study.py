"""The tuning study: Optuna proposes designs, each trial flies the case set on Dask, the study resumes.

A *design* is a flat mapping of scenario paths below ``controller`` to values
(``weights.position``, ``horizon``, ``control_horizon``, ``governor.velocity``); the trial's Optuna
parameters have the same names. A trial builds, for every case, one scenario per tuned MPC and
one for the LQR of the same weights and governor (the MPC's fallback, the reference of the
"never worse than its LQR" constraint; it does not depend on N and M). Each run is a plain case
dict flown by :func:`~tiltrotor_drake.experiments.sweep.run_case` on a Dask worker (workers build
their own Diagram and design: the terminal-cost LMI of new weights is solved there and cached on
disk by its inputs). Its row is written at once to ``DIR/cases/<id>.parquet`` under an id that
is a hash of the scenario, so a run is never flown twice: not by a resumed study, not by two
trials that share it (the LQR of equal weights).

The study lives in ``DIR/study.db`` (Optuna's SQLite storage); ``DIR/tuning.json`` records the
specification's fingerprint, so a folder belongs to one specification. ``trials`` is the number
of finished trials the study should hold: a rerun continues up to it; a trial left running by an
interrupted process is marked failed (``interrupted``) and its design flown again first (its
finished runs are reused).
"""

from __future__ import annotations

import hashlib
import json
import pathlib
import sys
import time
import warnings
from collections.abc import Callable
from typing import Any

import pandas as pd

from tiltrotor_drake.errors import UsageError
from tiltrotor_drake.experiments.outputs import claim_job_dir
from tiltrotor_drake.experiments.scenarios import scenario_from_dict
from tiltrotor_drake.experiments.tuning.objectives import CONSTRAINTS, Score, score
from tiltrotor_drake.experiments.tuning.spec import (
    RUN_DIGITS,
    Case,
    TuningSpec,
    design_ranges,
    spec_fingerprint,
    trial_scenario,
)

#: The file that records which specification a tuning folder belongs to.
MANIFEST = "tuning.json"
#: Optuna's storage of the study, inside the folder.
STORAGE = "study.db"


# ----------------------------------------------------------------------------- designs
def suggest(trial, spec: TuningSpec) -> dict[str, Any]:
    """The design an Optuna ``trial`` proposes within the specification's ranges."""
    design: dict[str, Any] = {}
    for key, (kind, (low, high)) in design_ranges(spec).items():
        if kind == "int":
            design[key] = trial.suggest_int(key, int(low), int(high))
        else:
            design[key] = trial.suggest_float(key, float(low), float(high), log=kind == "log")
    return design


def baseline_design(spec: TuningSpec, cases: list[Case]) -> dict[str, Any] | None:
    """The dissertation's design in the search space's coordinates (factors 1, the first case's N, M and
    governor), or None when a range leaves it out."""
    first = scenario_from_dict(trial_scenario(cases[0], spec.controllers[0], {}))
    c = first.controller
    values = {"horizon": c.horizon, "control_horizon": first.control_horizon()}
    values.update({f"governor.{k}": v for k, v in vars(c.governor).items()})
    design = {}
    for key, (_, (low, high)) in design_ranges(spec).items():
        value = 1.0 if key.startswith("weights.") else values[key]
        if not low <= value <= high:
            return None
        design[key] = value
    return design


def _run_id(kind: str, scenario: dict[str, Any]) -> str:
    digest = hashlib.sha256(json.dumps(scenario, sort_keys=True, default=repr).encode()).hexdigest()
    return f"{kind}_{digest[:RUN_DIGITS]}"


def trial_runs(spec: TuningSpec, cases: list[Case], design: dict[str, Any]) -> list[dict[str, Any]]:
    """The plain run dicts of one design: every case by every tuned MPC, then every case by its LQR."""
    lqr_design = {k: v for k, v in design.items() if k not in ("horizon", "control_horizon")}
    runs = []
    for case in cases:
        for kind in [*spec.controllers, "lqr"]:
            scenario = trial_scenario(case, kind, lqr_design if kind == "lqr" else design)
            run_id = _run_id(kind, scenario)
            scenario["name"] = f"{spec.name}_{run_id}"
            runs.append({"case_id": run_id, "sample": 0, "controller": kind, "values": {}, "label": case.label,
                         "scenario": scenario, "wall_time_limit": spec.wall_time_limit})
    return runs


def actuator_ranges(cases: list[Case]) -> dict[str, dict[str, float]]:
    """Case label → the actuator ranges the input TV is measured against: thrust [N], torque [N·m]."""
    out = {}
    for case in cases:
        a = scenario_from_dict(case.scenario).actuators
        out[case.label] = {"thrust": a.thrust_max - a.thrust_min, "torque": 2.0 * a.torque_max}
    return out


# ----------------------------------------------------------------------------- running the runs
class RunStore:
    """The finished runs of a folder: ``cases/<id>.parquet``, one row each (written atomically)."""

    def __init__(self, out_dir: pathlib.Path) -> None:
        self.dir = out_dir / "cases"
        self.dir.mkdir(parents=True, exist_ok=True)

    def get(self, run_id: str) -> dict[str, Any] | None:
        path = self.dir / f"{run_id}.parquet"
        if not path.is_file():
            return None
        return pd.read_parquet(path).iloc[0].to_dict()

    def put(self, row: dict[str, Any]) -> None:
        path = self.dir / f"{row['case_id']}.parquet"
        tmp = path.with_suffix(".tmp")
        pd.DataFrame([row]).to_parquet(tmp, index=False)
        tmp.replace(path)


def _leaders(runs: list[dict[str, Any]]) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """``runs`` split in two waves: the LQR runs and the first run of each MPC kind, then the other MPC runs.

    A trial's MPC runs of one kind share their weights, so their terminal-cost LMI: the first wave
    solves it once (and caches it on disk), the second reads it, instead of every worker solving
    the same LMI at the same time.
    """
    first, rest, seen = [], [], set()
    for run in runs:
        kind = run["controller"]
        if kind == "lqr" or kind not in seen:
            seen.add(kind)
            first.append(run)
        else:
            rest.append(run)
    return first, rest


class Runner:
    """Flies run dicts not yet in the :class:`RunStore`: in this process (``workers`` 0) or on Dask (a new
    ``LocalCluster`` of ``workers`` processes, or the cluster at ``scheduler``), through the sweep's
    :func:`~tiltrotor_drake.experiments.sweep.run_case`, which never raises (a failure is a row)."""

    def __init__(self, store: RunStore, workers: int = 2, scheduler: str | None = None) -> None:
        self.store, self.client, self.cluster = store, None, None
        self.flown = 0
        if scheduler is not None or workers > 0:
            from tiltrotor_drake.experiments import sweep  # the sweep's cluster and worker set-up

            self.client, self.cluster = sweep._connect(workers, scheduler)
            self.client.run(sweep._warm_worker, [])

    def run(self, runs: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
        """Run id → row for every run of ``runs`` (finished ones read back, the others flown now)."""
        from tiltrotor_drake.experiments.sweep import run_case

        rows = {r["case_id"]: row for r in runs if (row := self.store.get(r["case_id"])) is not None}
        todo = list({r["case_id"]: r for r in runs if r["case_id"] not in rows}.values())
        if self.client is None:
            for run in todo:
                rows[run["case_id"]] = self._keep(run_case(run))
            return rows
        first, rest = _leaders(todo)
        rows.update(self._on_dask(first))  # the terminal-cost LMI of each MPC solved once, then read from disk
        rows.update(self._on_dask(rest))
        return rows

    def _on_dask(self, runs: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
        from dask.distributed import as_completed

        from tiltrotor_drake.experiments.sweep import run_case

        rows = {}
        futures = {self.client.submit(run_case, run, pure=False): run for run in runs}
        for future in as_completed(list(futures)):
            run = futures[future]
            try:
                row = future.result()
            except Exception as err:  # a worker died: that run failed, the others go on
                row = {"case_id": run["case_id"], "sample": 0, "controller": run["controller"], "status": "failed",
                       "reason": f"worker error: {type(err).__name__}: {err}"}
            rows[run["case_id"]] = self._keep(row)
        return rows

    def _keep(self, row: dict[str, Any]) -> dict[str, Any]:
        self.store.put(row)
        self.flown += 1
        return row

    def close(self) -> None:
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def evaluate(spec: TuningSpec, cases: list[Case], design: dict[str, Any], runner: Runner,
             ranges: dict[str, dict[str, float]]) -> Score:
    """Fly one design's runs and score them (:func:`~tiltrotor_drake.experiments.tuning.objectives.score`)."""
    runs = trial_runs(spec, cases, design)
    rows = runner.run(runs)
    mpc = [{"label": r["label"], "controller": r["controller"], "row": rows[r["case_id"]]}
           for r in runs if r["controller"] != "lqr"]
    lqr = {r["label"]: rows[r["case_id"]] for r in runs if r["controller"] == "lqr"}
    return score(spec.objectives, mpc, lqr, ranges, spec.lqr_tolerance)


# ----------------------------------------------------------------------------- the study
def make_sampler(spec: TuningSpec):
    """The specification's multi-objective sampler, seeded; it reads each trial's constraints (set by the
    objective with ``trial.set_constraint``)."""
    import optuna

    if spec.sampler == "tpe":
        return optuna.samplers.TPESampler(seed=spec.seed, multivariate=True, n_startup_trials=min(10, spec.population))
    return optuna.samplers.NSGAIISampler(population_size=spec.population, seed=spec.seed)


def prepare_dir(out_dir: str | pathlib.Path, spec: TuningSpec, cases: list[Case], overwrite: bool = False) -> pathlib.Path:
    """Make ``out_dir`` this study's folder: new or empty (gets :data:`MANIFEST`), or a folder of this same
    specification (resumed); anything else is a one-line error unless ``overwrite`` (deletes it first)."""
    def refusal(old):
        return ("is not empty and holds no tuning study" if old is None else
                f"holds study {old.get('name')!r} of another specification")

    manifest = {"fingerprint": spec_fingerprint(spec, cases), "name": spec.name}
    return claim_job_dir(out_dir, MANIFEST, manifest, refusal, overwrite)


def open_study(spec: TuningSpec, out: pathlib.Path):
    """The Optuna study of ``out`` (created, or loaded to continue)."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    return optuna.create_study(storage=f"sqlite:///{out / STORAGE}", study_name=spec.name, load_if_exists=True,
                               directions=["minimize"] * len(spec.objectives), sampler=make_sampler(spec))


def finished(study) -> int:
    """Trials that count towards ``--trials``: complete, or failed other than by an interruption."""
    from optuna.trial import TrialState

    return sum(t.state is TrialState.COMPLETE or (t.state is TrialState.FAIL and not t.user_attrs.get("interrupted"))
               for t in study.get_trials(deepcopy=False))


def recover_interrupted(study) -> int:
    """Mark the trials an interrupted process left running as failed (``interrupted``) and queue the design of
    every interrupted trial not queued again yet (``retry_of``); returns how many were queued."""
    from optuna.trial import TrialState

    for trial in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        study._storage.set_trial_user_attr(trial._trial_id, "interrupted", True)
        study._storage.set_trial_state_values(trial._trial_id, TrialState.FAIL)
    trials = study.get_trials(deepcopy=False)
    retried = {t.user_attrs.get("retry_of") for t in trials}
    queued = 0
    for trial in trials:
        if trial.user_attrs.get("interrupted") and trial.params and trial.number not in retried:
            study.enqueue_trial(trial.params, user_attrs={"retry_of": trial.number}, skip_if_exists=False)
            queued += 1
    return queued


def _objective(spec: TuningSpec, cases: list[Case], runner: Runner, ranges: dict[str, dict[str, float]],
               report: Callable[[str], None]):
    def objective(trial) -> list[float]:
        t0 = time.perf_counter()
        design = suggest(trial, spec)
        try:
            result = evaluate(spec, cases, design, runner, ranges)
        except KeyboardInterrupt:  # not the design's failure: a rerun flies it again
            trial.set_user_attr("interrupted", True)
            raise
        for name, value in zip(CONSTRAINTS, result.constraints):
            trial.set_constraint(name, value)
        trial.set_user_attr("cases", result.cases)
        trial.set_user_attr("wall_time_s", time.perf_counter() - t0)
        values = ", ".join(f"{n} {v:.4g}" for n, v in zip(spec.objectives, result.values))
        report(f"trial {trial.number}: {values}; {'feasible' if result.feasible else 'infeasible'} "
               f"({int(result.constraints[0])} runs lost, LQR excess {result.constraints[1]:+.3g} m) "
               f"in {time.perf_counter() - t0:.1f} s")
        return result.values

    return objective


def run_study(spec: TuningSpec, cases: list[Case], out_dir: str | pathlib.Path, trials: int, workers: int = 2,
              scheduler: str | None = None, overwrite: bool = False, progress: bool = True) -> pd.DataFrame:
    """Run the study up to ``trials`` finished trials in ``out_dir`` and write its outputs; return the trials.

    ``workers`` 0 flies the runs in this process (no Dask); otherwise a LocalCluster of ``workers``
    processes, or the cluster at ``scheduler``. Outputs: :mod:`~tiltrotor_drake.experiments.tuning.outputs`.
    """
    import optuna

    from tiltrotor_drake.experiments.tuning.outputs import write_outputs

    if not (isinstance(trials, int) and trials >= 1):
        raise UsageError(f"--trials: must be >= 1, got {trials}")
    if scheduler is None and not (isinstance(workers, int) and workers >= 0):
        raise UsageError(f"--workers: must be >= 0, got {workers}")
    out = prepare_dir(out_dir, spec, cases, overwrite)
    report = (lambda line: print(f"{spec.name}: {line}", file=sys.stderr)) if progress else (lambda line: None)
    ranges = actuator_ranges(cases)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        study = open_study(spec, out)
        if recovered := recover_interrupted(study):
            report(f"{recovered} interrupted trial(s): their designs are flown again first")
        if spec.baseline and not study.get_trials(deepcopy=False):
            design = baseline_design(spec, cases)
            if design is not None:
                study.enqueue_trial(design, user_attrs={"baseline": True})
        remaining = trials - finished(study)
        if remaining > 0:
            runner = Runner(RunStore(out), workers, scheduler)
            try:
                study.optimize(_objective(spec, cases, runner, ranges, report), n_trials=remaining, catch=(Exception,))
            finally:
                runner.close()
            report(f"{runner.flown} runs flown, {remaining} trial(s)")
        return write_outputs(study, spec, cases, out, report)
