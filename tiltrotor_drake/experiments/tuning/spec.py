"""The tuning specification: the cases a design flies, the controllers, the search space, the objectives.

A specification (YAML, loaded strictly like a sweep's: every mistake is one
:class:`~tiltrotor_drake.errors.ConfigError` line before any trial starts) holds

* ``cases``: the scenario set, each a scenario (``scenario``: an embedded name or a file, relative
  to the specification) with its own ``overrides``; ``overrides`` and ``duration`` at the top apply
  to every case;
* ``controllers``: the MPC kinds each trial designs and flies on every case;
* ``search``: the ranges of the weight factors per group (log-uniform), of the horizons N and M
  (integers) and of the governor's bounds (uniform); a quantity without a range keeps each case's value;
* ``objectives`` (minimized), ``sampler`` (``nsga2`` or ``tpe``), ``seed``, ``population`` (NSGA-II),
  ``lqr_tolerance`` (the "never worse than its LQR" constraint), ``best`` (which Pareto trial
  ``best.yaml`` holds) and ``baseline`` (first trial: the dissertation's design).
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import pathlib
from dataclasses import dataclass, field
from typing import Any

from tiltrotor_drake.control.kinds import ControllerKind
from tiltrotor_drake.errors import ConfigError
from tiltrotor_drake.experiments.scenarios import MAX_HORIZON, apply_overrides, find_scenario, scenario_from_dict
from tiltrotor_drake.experiments.scenarios.controller import WeightFactors
from tiltrotor_drake.experiments.scenarios.names import MAX_SPEC_NAME_CHARS, name_rule
from tiltrotor_drake.experiments.scenarios.vehicle import resolve_vehicle
from tiltrotor_drake.experiments.schema import (
    NONNEGATIVE,
    POSITIVE,
    Rule,
    between,
    build,
    check_rules,
    check_types,
    load_yaml_file,
    one_of,
    rules,
    vector,
)

#: What a trial can minimize (each a mean over the flown cases of every tuned controller).
OBJECTIVES: dict[str, str] = {
    "position_rmse": "position RMSE [m]: √(MSE_x + MSE_y + MSE_z)",
    "input_tv": "input total variation [1/s]: Σ over the 4 inputs of TV / actuator range, per second flown",
    "load_swing": "largest load swing [rad] from the reference",
}
#: Axis labels of the objectives.
OBJECTIVE_LABELS: dict[str, str] = {"position_rmse": "position RMSE [m]", "input_tv": "input TV per second [1/s]",
                                    "load_swing": "largest load swing [rad]"}
#: The Optuna samplers a specification may name.
SAMPLERS = ("nsga2", "tpe")
#: The MPC kinds that can be tuned (the LQR is each design's reference, not a tuned controller).
TUNABLE = tuple(k.value for k in ControllerKind if k is not ControllerKind.LQR)

_FACTOR_RANGE = Rule(length=2, item=POSITIVE, interval=True)
_POSITIVE_RANGE = Rule(length=2, item=POSITIVE, interval=True)
_HORIZON_RANGE = vector(2, item=between(1, MAX_HORIZON))

#: ``search.weights``: one optional [low, high] range per field of the scenario's ``controller.weights``.
WeightRanges = rules(**{f.name: _FACTOR_RANGE for f in dataclasses.fields(WeightFactors)})(dataclasses.make_dataclass(
    "WeightRanges", [(f.name, list[float] | None, field(default=None)) for f in dataclasses.fields(WeightFactors)]))
WeightRanges.__doc__ = ("Ranges [low, high] (0 < low < high) of the weight factors per group, searched log-uniformly; "
                        "the group names are those of the scenario's controller.weights.")
WeightRanges.__module__ = __name__


@rules(position=_POSITIVE_RANGE, velocity=_POSITIVE_RANGE, heading=_POSITIVE_RANGE, rejoin_rate=_POSITIVE_RANGE)
@dataclass
class GovernorRanges:
    """Ranges [low, high] of the reference governor's bounds (``controller.governor``), searched uniformly:
    position [m], velocity [m/s], heading [rad], rejoin_rate [rad/s]."""

    position: list[float] | None = None
    velocity: list[float] | None = None
    heading: list[float] | None = None
    rejoin_rate: list[float] | None = None


@rules(horizon=_HORIZON_RANGE, control_horizon=_HORIZON_RANGE)
@dataclass
class SearchSpace:
    """What a trial chooses: weight factors, horizon N and control horizon M ([low, high], integers; M is
    capped at the trial's N), governor bounds. Left out: each case keeps its own value."""

    weights: WeightRanges = field(default_factory=WeightRanges)  # type: ignore[valid-type]
    horizon: list[int] | None = None
    control_horizon: list[int] | None = None
    governor: GovernorRanges = field(default_factory=GovernorRanges)

    def dimensions(self) -> int:
        """How many quantities the search varies."""
        ranges = [*dataclasses.astuple(self.weights), self.horizon, self.control_horizon,
                  *dataclasses.astuple(self.governor)]
        return sum(r is not None for r in ranges)


@dataclass
class CaseSpec:
    """One case of the set: ``scenario`` (an embedded name or a YAML file relative to the specification),
    its ``overrides`` (``key.path=value``, as ``--set``) and a ``label`` (default: the scenario's name)."""

    scenario: str = ""
    overrides: list[str] = field(default_factory=list)
    label: str = ""


@rules(name=name_rule(MAX_SPEC_NAME_CHARS), controllers=vector(item=one_of(TUNABLE), min_length=1), objectives=vector(item=one_of(tuple(OBJECTIVES)),
                                                                                  min_length=1),
       sampler=one_of(SAMPLERS), seed=between(0, 2**31 - 1), population=between(2, 10_000), duration=POSITIVE,
       lqr_tolerance=NONNEGATIVE, cases=vector(min_length=1),
       wall_time_limit=Rule(low=0.0, low_open=True, allow_inf=True, note=".inf: no limit"))
@dataclass
class TuningSpec:
    """A tuning study (see the module docstring for each field)."""

    name: str = "tuning"
    cases: list[CaseSpec] = field(default_factory=list)
    controllers: list[str] = field(default_factory=lambda: ["ni_ssmpc"])
    overrides: list[str] = field(default_factory=list)
    duration: float | None = None
    search: SearchSpace = field(default_factory=SearchSpace)
    objectives: list[str] = field(default_factory=lambda: ["position_rmse", "input_tv"])
    sampler: str = "nsga2"
    population: int = 8
    seed: int = 0
    lqr_tolerance: float = 0.0
    best: str = "knee"
    baseline: bool = True
    wall_time_limit: float = 300.0

    def validate(self) -> TuningSpec:
        """Check every field (rules on the classes), then the fields that depend on each other."""
        check_rules(self)
        for name in ("controllers", "objectives"):
            values = getattr(self, name)
            if len(set(values)) != len(values):
                raise ConfigError(f"{name}: each entry once, got {values}")
        if self.best not in ("knee", *self.objectives):
            raise ConfigError(f"best: 'knee' or one of the objectives ({', '.join(self.objectives)}), got {self.best!r}")
        s = self.search
        for name in ("horizon", "control_horizon"):
            r = getattr(s, name)
            if r is not None and r[0] > r[1]:
                raise ConfigError(f"search.{name}: must be [low, high] with low <= high, got {r}")
        if s.dimensions() == 0:
            raise ConfigError("search: give at least one range (weights, horizon, control_horizon or governor)")
        for i, case in enumerate(self.cases):
            if not case.scenario:
                raise ConfigError(f"cases[{i}].scenario: required (an embedded scenario name or a YAML file)")
        return self


@dataclass
class Case:
    """A resolved case: its label and its scenario as a plain dict (overrides and duration applied)."""

    label: str
    scenario: dict[str, Any]


def load_tuning_spec(path: str | pathlib.Path) -> tuple[TuningSpec, list[Case]]:
    """Load and validate a tuning YAML; return the spec and its resolved cases. Fails before any trial starts."""
    path = pathlib.Path(path)
    data = load_yaml_file(path, "tuning specification")
    try:
        return spec_from_dict(data, base_dir=path.parent)
    except ConfigError as err:
        raise ConfigError(f"{path.name}: {err}") from None


def spec_from_dict(data: dict[str, Any], base_dir: pathlib.Path | None = None) -> tuple[TuningSpec, list[Case]]:
    """Validate a tuning dict strictly; resolve every case and build the extreme designs' scenarios once."""
    if not isinstance(data, dict):
        raise ConfigError("a tuning specification must be a mapping")
    check_types(TuningSpec, data, "")
    spec = build(TuningSpec, data).validate()
    cases = [_resolve_case(spec, i, case, base_dir) for i, case in enumerate(spec.cases)]
    labels = [c.label for c in cases]
    if len(set(labels)) != len(labels):
        raise ConfigError(f"cases: the labels must differ (give each a label), got {labels}")
    for kind in spec.controllers:  # the runs' names: <spec name>_<kind>_<20 hex digits>
        try:
            scenario_from_dict({**cases[0].scenario, "name": run_name(spec, kind, "0" * RUN_DIGITS)})
        except ConfigError as err:
            raise ConfigError(f"name: {spec.name!r} does not make valid run names ({err})") from None
    for corner in corner_designs(spec, cases):
        for case in cases:
            for kind in spec.controllers:
                try:
                    scenario_from_dict(trial_scenario(case, kind, corner))
                except ConfigError as err:
                    raise ConfigError(f"search: case {case.label!r} with {_show(corner)}: {err}") from None
    return spec, cases


# ----------------------------------------------------------------------------- designs
#: Hex digits of the hash of a run's scenario in its id.
RUN_DIGITS = 20


def run_name(spec: TuningSpec, kind: str, digest: str) -> str:
    """The id of a run (``<kind>_<digest>``) and, prefixed with the study's name, its scenario's name."""
    return f"{spec.name}_{kind}_{digest[:RUN_DIGITS]}"


def design_ranges(spec: TuningSpec) -> dict[str, tuple[str, list[float] | list[int]]]:
    """Design key → (distribution, [low, high]): ``log`` (weights), ``int`` (horizons), ``float`` (governor)."""
    s = spec.search
    out: dict[str, tuple[str, Any]] = {}
    for name, r in vars(s.weights).items():
        if r is not None:
            out[f"weights.{name}"] = ("log", r)
    for name in ("horizon", "control_horizon"):
        if getattr(s, name) is not None:
            out[name] = ("int", getattr(s, name))
    for name, r in vars(s.governor).items():
        if r is not None:
            out[f"governor.{name}"] = ("float", r)
    return out


def corner_designs(spec: TuningSpec, cases: list[Case]) -> list[dict[str, Any]]:
    """The designs at the low and the high corner of the search space (checked before any trial)."""
    ranges = design_ranges(spec)
    return [{k: (int(r[i]) if kind == "int" else float(r[i])) for k, (kind, r) in ranges.items()} for i in (0, 1)]


def _set(node: dict[str, Any], path: str, value: Any) -> None:
    *parents, last = path.split(".")
    for key in parents:
        child = node.get(key)
        node[key] = child = dict(child) if isinstance(child, dict) else {}
        node = child
    node[last] = value


def trial_scenario(case: Case, kind: str, design: dict[str, Any]) -> dict[str, Any]:
    """The scenario dict of ``case`` flown by controller ``kind`` with ``design`` (M capped at the design's N)."""
    scenario = copy.deepcopy(case.scenario)
    controller = scenario.get("controller")
    controller = scenario["controller"] = dict(controller) if isinstance(controller, dict) else {}
    controller["kind"] = kind
    for key, value in design.items():
        if key != "control_horizon":
            _set(controller, key, value)
    if "control_horizon" in design:
        controller["control_horizon"] = min(int(design["control_horizon"]), int(controller.get("horizon", 5)))
    return scenario



def _show(design: dict[str, Any]) -> str:
    return ", ".join(f"{k}={v}" for k, v in design.items()) or "its own settings"


def _resolve_case(spec: TuningSpec, i: int, case: CaseSpec, base_dir: pathlib.Path | None) -> Case:
    """The scenario dict of ``case`` (file or embedded name, the spec's overrides then the case's, the duration)."""
    where = f"cases[{i}]"
    candidate = pathlib.Path(case.scenario)
    if base_dir is not None and not candidate.is_absolute() and (base_dir / candidate).is_file():
        candidate = base_dir / candidate
    try:
        path = find_scenario(candidate)
        data = resolve_vehicle(load_yaml_file(path, "scenario"), path.parent)
        data = apply_overrides(apply_overrides(data, spec.overrides), case.overrides)
        if spec.duration is not None:
            data["duration"] = spec.duration
        scenario = scenario_from_dict(data)
    except ConfigError as err:
        raise ConfigError(f"{where} ({case.scenario}): {err}") from None
    return Case(label=case.label or scenario.name, scenario=copy.deepcopy(data))


def spec_fingerprint(spec: TuningSpec, cases: list[Case]) -> str:
    """SHA-256 (hex) of everything that defines a study: every field of ``spec`` and the resolved cases."""
    payload = json.dumps({"spec": dataclasses.asdict(spec), "cases": [dataclasses.asdict(c) for c in cases]},
                         sort_keys=True, default=repr)
    return hashlib.sha256(payload.encode()).hexdigest()
