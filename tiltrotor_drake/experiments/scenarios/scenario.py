"""The scenario root: the :class:`Scenario` tree, its cross-field checks, loading with overrides.

:func:`load_scenario` reads a file with :mod:`tiltrotor_drake.experiments.schema`,
:func:`scenario_from_dict` applies ``--set`` overrides (:func:`apply_overrides`), checks
every key and type against the schema, builds the dataclasses and
:meth:`Scenario.validate` checks every field, then the fields that depend on each other.
"""

import dataclasses
import math
import pathlib
from dataclasses import dataclass, field
from typing import Any

import yaml

from tiltrotor_drake.control.constraints import Arena, StateBox
from tiltrotor_drake.control.kinds import ControllerKind
from tiltrotor_drake.control.qp import QpBackend
from tiltrotor_drake.errors import ConfigError
from tiltrotor_drake.experiments.scenarios.arena import ArenaConfig
from tiltrotor_drake.experiments.scenarios.common import check, parse_enum
from tiltrotor_drake.experiments.scenarios.controller import ControllerConfig
from tiltrotor_drake.experiments.scenarios.disturbances import DisturbanceConfig, table_4_steps
from tiltrotor_drake.experiments.scenarios.initial import InitialConfig
from tiltrotor_drake.experiments.scenarios.link import LinkConfig
from tiltrotor_drake.experiments.scenarios.names import find_scenario, name_rule, text_rule
from tiltrotor_drake.experiments.scenarios.output import MAX_LOG_SAMPLES, LoggingConfig, VisualizationConfig
from tiltrotor_drake.experiments.scenarios.plant import ActuatorLimits, PlantConfig
from tiltrotor_drake.experiments.scenarios.sensors import EstimationConfig, SensorsConfig
from tiltrotor_drake.experiments.scenarios.trajectory import CircleConfig, TrajectoryConfig
from tiltrotor_drake.experiments.scenarios.uncertainty import UncertaintyConfig
from tiltrotor_drake.experiments.scenarios.vehicle import VehicleConfig, resolve_vehicle
from tiltrotor_drake.experiments.schema import (
    POSITIVE,
    Rule,
    between,
    build,
    check_rules,
    check_types,
    load_yaml_file,
    parse_yaml,
    rules,
)
from tiltrotor_drake.model.params import TiltrotorParams
from tiltrotor_drake.sensing.link import LinkDirection, LinkLossModel
from tiltrotor_drake.systems.closed_loop import PlantModel

#: Default wall-clock limit of one run [s] (the run stops with status ``timeout``).
DEFAULT_WALL_TIME_LIMIT = 3600.0


@rules(name=name_rule(), description=text_rule(), duration=POSITIVE, seed=between(0, 2**63 - 1),
       wall_time_limit=Rule(low=0.0, low_open=True, allow_inf=True, note=".inf: no limit"))
@dataclass
class Scenario:
    """One closed-loop run: plant, controller, trajectory, arena, disturbances, duration [s], seed.

    ``name`` starts the run's progress lines and names its recording: at most
    :data:`~tiltrotor_drake.experiments.scenarios.names.MAX_NAME_CHARS` characters of a safe set
    (:func:`~tiltrotor_drake.experiments.scenarios.names.check_name`).
    """

    name: str = "scenario"
    description: str = ""
    duration: float = 100.0
    seed: int = 0
    wall_time_limit: float = DEFAULT_WALL_TIME_LIMIT
    plant: PlantConfig = field(default_factory=PlantConfig)
    vehicle: VehicleConfig = field(default_factory=VehicleConfig)
    uncertainty: UncertaintyConfig = field(default_factory=UncertaintyConfig)
    actuators: ActuatorLimits = field(default_factory=ActuatorLimits)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    trajectory: TrajectoryConfig = field(default_factory=TrajectoryConfig)
    arena: ArenaConfig = field(default_factory=ArenaConfig)
    initial: InitialConfig = field(default_factory=InitialConfig)
    disturbances: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    logging: LoggingConfig = field(default_factory=LoggingConfig)
    visualization: VisualizationConfig = field(default_factory=VisualizationConfig)
    sensors: SensorsConfig = field(default_factory=SensorsConfig)
    estimation: EstimationConfig = field(default_factory=EstimationConfig)
    link: LinkConfig = field(default_factory=LinkConfig)

    # ------------------------------------------------------------------ derived, validated
    def plant_model(self) -> PlantModel:
        return parse_enum(PlantModel, self.plant.model, "plant.model")  # type: ignore[return-value]

    def controller_kind(self) -> ControllerKind:
        return parse_enum(ControllerKind, self.controller.kind, "controller.kind")  # type: ignore[return-value]

    def qp_solver(self) -> QpBackend:
        return parse_enum(QpBackend, self.controller.qp_solver, "controller.qp_solver")  # type: ignore[return-value]

    def control_horizon(self) -> int:
        if self.controller.control_horizon is not None:
            return self.controller.control_horizon
        return 1 if self.controller_kind() is ControllerKind.I_SSMPC else 2

    def arena_box(self) -> Arena:
        """The position box the controllers keep the vehicle in (``arena``), world frame [m]."""
        return _control_layer(self.arena.box, "")

    def state_box(self) -> StateBox:
        """The symmetric state bounds of the controllers (``controller.state_box``)."""
        return _control_layer(self.controller.state_box.box, "controller.")

    def link_direction(self) -> LinkDirection:
        return parse_enum(LinkDirection, self.link.directions, "link.directions")  # type: ignore[return-value]

    def link_loss_model(self) -> LinkLossModel:
        return parse_enum(LinkLossModel, self.link.loss_model, "link.loss_model")  # type: ignore[return-value]

    def link_period(self) -> float:
        """Packet period [s] of the link (default: the controller's sample time)."""
        return self.link.period if self.link.period is not None else self.controller.sample_time

    def estimator_period(self) -> float:
        """Update period [s] of the estimator."""
        return 1.0 / self.estimation.rate_hz

    def _validate_integrator(self) -> None:
        from pydrake.systems.analysis import GetIntegrationSchemes

        p = self.plant
        schemes = GetIntegrationSchemes()
        check(p.integrator in schemes, "plant.integrator", f"must be one of {', '.join(schemes)}, got {p.integrator!r:.60}")
        if p.fixed_step is not None:
            ratio = self.controller.sample_time / p.fixed_step if p.fixed_step > 0 else math.nan
            check(math.isfinite(p.fixed_step) and p.fixed_step > 0 and abs(ratio - round(ratio)) < 1e-9 and ratio >= 1,
                  "plant.fixed_step", f"must divide the controller's sample time ({self.controller.sample_time} s), "
                  f"got {p.fixed_step}")
        check(math.isfinite(p.accuracy) and 0 < p.accuracy < 1, "plant.accuracy", f"must be in (0, 1), got {p.accuracy}")
        check(math.isfinite(p.max_step) and p.max_step > 0, "plant.max_step", f"must be positive, got {p.max_step}")

    def _validate_sensors(self) -> None:
        """Checks that relate the sensor loop to the controller (field ranges: :func:`check_rules`)."""
        e = self.estimation
        ratio = self.controller.sample_time * e.rate_hz
        check(abs(ratio - round(ratio)) < 1e-6 and round(ratio) >= 1, "estimation.rate_hz",
              f"the controller's sample time ({self.controller.sample_time} s) must be a whole number of estimator periods, got {ratio:.4g}")

    def _validate_link(self) -> None:
        """Checks that relate the link to the controller (field ranges: :func:`check_rules`)."""
        k = self.link
        period = self.link_period()
        ratio = self.controller.sample_time / period
        check(abs(ratio - round(ratio)) < 1e-6 and round(ratio) >= 1, "link.period",
              f"the controller's sample time ({self.controller.sample_time} s) must be a whole number of link periods, got {ratio:.4g}")
        check(k.timeout < period, "link.timeout", f"must be in [0, link period = {period} s), got {k.timeout}")

    def nominal_params(self) -> TiltrotorParams:
        """The controller's model parameters: the ``vehicle`` block's (Table 1 by default)."""
        return self.vehicle.params()

    def plant_params(self) -> TiltrotorParams:
        """The simulated plant's parameters (nominal with the uncertainty applied)."""
        try:
            return self.uncertainty.apply(self.nominal_params())
        except ValueError as err:
            raise ValueError(f"uncertainty: {err}") from None

    def log_period(self) -> float:
        """Period [s] of the logged time series (default: the controller's sample time)."""
        return self.logging.period if self.logging.period is not None else self.controller.sample_time

    def validate(self) -> "Scenario":
        """Check every field of every block (enabled or not), then the fields that depend on each other.

        Raises :class:`~tiltrotor_drake.errors.ConfigError` (a ``ValueError``) naming the first bad field.
        """
        check_rules(self)
        self.vehicle.validate()
        self._validate_integrator()
        c = self.controller
        M = self.control_horizon()
        check(M <= c.horizon, "controller.control_horizon", f"must be in [1, horizon={c.horizon}], got {M}")
        if c.gain == "appendix_a2":
            check(self.controller_kind() is ControllerKind.LQR, "controller.gain", "appendix_a2 is an LQR gain (kind: lqr)")
            check(not c.lqr_scheduled, "controller.gain", "appendix_a2 is one hover gain: lqr_scheduled must be false")
            check(abs(c.sample_time - 0.012) < 1e-12, "controller.gain",
                  f"appendix_a2 is designed for sample_time 0.012 s, got {c.sample_time}")
        a = self.actuators
        check(a.thrust_min < a.thrust_max, "actuators.thrust_max", f"must exceed thrust_min ({a.thrust_min}), got {a.thrust_max}")
        trajectory = self.trajectory.build()
        self.arena_box()
        self.arena.check_reference(trajectory, self.duration)
        self.initial.validate()
        self.state_box()
        samples = self.duration / self.log_period()
        check(samples <= MAX_LOG_SAMPLES, "logging.period",
              f"{self.duration:g} s logged every {self.log_period():g} s is {samples:.3g} samples per logger, more than "
              f"{MAX_LOG_SAMPLES:,}; set logging.period >= {self.duration / MAX_LOG_SAMPLES:.3g} s")
        if self.sensors.enabled:
            self._validate_sensors()
        if self.link.enabled:
            self._validate_link()
        return self

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (YAML-able; what sweep workers receive)."""
        return dataclasses.asdict(self)

    def to_yaml(self) -> str:
        return yaml.safe_dump(self.to_dict(), sort_keys=False)


def _control_layer(make, prefix: str):
    """``make()`` (an Arena or a StateBox), its ValueError as a ConfigError (its message names the field)."""
    try:
        return make()
    except ValueError as err:
        raise ConfigError(f"{prefix}{err}") from None


def apply_overrides(data: dict[str, Any], overrides: list[str] | None) -> dict[str, Any]:
    """Apply ``key.sub=value`` overrides (values parsed as YAML) to a copy of a raw scenario dict.

    Only the mappings on an override's path are copied (a deep copy of a 10 MB scenario
    costs more than parsing it); ``data`` itself is not changed.
    """
    data = dict(data) if data else {}
    for item in overrides or []:
        if "=" not in item:
            raise ConfigError(f"--set {item!r:.80}: expected key=value, e.g. controller.horizon=8")
        path, raw = item.split("=", 1)
        keys = [k.strip() for k in path.strip().split(".")]
        if not path.strip() or not all(keys):
            raise ConfigError(f"--set {item!r:.80}: empty key")
        node = data
        for i, k in enumerate(keys[:-1]):
            child = node.get(k)
            if child is not None and not isinstance(child, dict):
                raise ConfigError(f"--set {path}: {'.'.join(keys[:i + 1])} is not a mapping")
            node[k] = child = dict(child) if child else {}
            node = child
        node[keys[-1]] = parse_yaml(raw, f"--set {item if len(item) <= 80 else item[:77] + '...'}", lines=False)
    return data


def scenario_from_dict(data: dict[str, Any] | None, overrides: list[str] | None = None) -> Scenario:
    """Build and validate a :class:`Scenario` from a plain dict (strictly typed)."""
    data = resolve_vehicle(apply_overrides(data or {}, overrides))
    check_types(Scenario, data, "")
    return build(Scenario, data).validate()


def yaml_error(path: pathlib.Path | str, err: yaml.YAMLError) -> ValueError:
    """A ValueError ``FILE:LINE:COLUMN: not valid YAML: PROBLEM`` (lines and columns from 1)."""
    mark = getattr(err, "problem_mark", None) or getattr(err, "context_mark", None)
    where = f"{path}:{mark.line + 1}:{mark.column + 1}" if mark is not None else str(path)
    problem = " ".join(str(p) for p in (getattr(err, "context", None), getattr(err, "problem", None)) if p)
    return ValueError(f"{where}: not valid YAML: {problem or str(err).splitlines()[0]}")


def _field_lines(text: str) -> dict[str, int]:
    """Dotted field path (``controller.horizon``, ``disturbances.steps[2].value``) -> line (from 1).

    For text that :func:`~tiltrotor_drake.experiments.schema.parse_yaml` read (its nesting is bounded);
    the node an alias repeats is walked once, at its anchor.
    """
    lines: dict[str, int] = {}
    seen: set[int] = set()

    def walk(node, where: str) -> None:
        if id(node) in seen:
            return
        seen.add(id(node))
        if isinstance(node, yaml.MappingNode):
            for key, value in node.value:
                path = f"{where}.{key.value}" if where else str(key.value)
                lines.setdefault(path, key.start_mark.line + 1)
                walk(value, path)
        elif isinstance(node, yaml.SequenceNode):
            for i, item in enumerate(node.value):
                lines.setdefault(f"{where}[{i}]", item.start_mark.line + 1)
                walk(item, f"{where}[{i}]")

    try:
        walk(yaml.compose(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader)), "")
    except yaml.YAMLError:
        pass
    return lines


def load_scenario(path: str | pathlib.Path, overrides: list[str] | None = None) -> Scenario:
    """Load a scenario YAML strictly, by path or by embedded name (``"helix"``, see :func:`list_scenarios`).

    ``overrides`` as ``["controller.horizon=8", ...]``. Every problem is one
    :class:`~tiltrotor_drake.errors.ConfigError` line naming the file and, where the YAML
    has it, the line: ``helix.yaml:7: controller.horizon: expected an integer``.
    """
    path = find_scenario(path)
    data = load_yaml_file(path, "scenario")
    try:
        return scenario_from_dict(resolve_vehicle(data, path.parent), overrides)
    except ConfigError as err:
        message = str(err)
        field = message.split(":", 1)[0].strip()
        line = _field_lines(path.read_text(encoding="utf-8")).get(field) if path.stat().st_size < 1_000_000 else None
        overridden = any(o.split("=", 1)[0].strip() == field for o in overrides or [])
        where = f"{path.name}:{line}" if line is not None and not overridden else path.name  # the line that says it
        raise ConfigError(f"{where}: {message}") from None


def chapter5_scenario(controller: str = "lqr", uncertainty: float = 0.0, duration: float = 100.0,
                      gain: str = "riccati") -> Scenario:
    """The Chapter 5 protocol: circle, Table 4 steps, q(0) = [3, 0, 1, 0…], ±uncertainty on masses and inertias.

    ``gain``: the LQR gain, ``riccati`` or ``appendix_a2`` (the dissertation's; LQR only).
    """
    k = 1.0 + uncertainty
    tag = f"{controller}_a2" if gain == "appendix_a2" else controller
    s = Scenario(
        name=f"ch5_{tag}_{'nominal' if uncertainty == 0 else f'{uncertainty:+.0%}'}",
        description="Chapter 5: circular trajectory (5.1-5.2), Table 4 disturbances, actuator saturation",
        duration=duration,
        controller=ControllerConfig(kind=controller, gain=gain),
        trajectory=TrajectoryConfig(circle=CircleConfig(), reference="dissertation"),
        disturbances=DisturbanceConfig(steps=table_4_steps()),
        uncertainty=UncertaintyConfig(mass_scale=k, inertia_scale=k, load_mass_scale=k),
    )
    return s.validate()
