"""Scenario schema: one closed-loop diagram per YAML file, loaded strictly.

A scenario is a tree of dataclasses, one module per block: :mod:`.trajectory`,
:mod:`.initial`, :mod:`.controller` (with its governor and state box), :mod:`.arena`,
:mod:`.disturbances`, :mod:`.vehicle`, :mod:`.uncertainty`, :mod:`.plant` (and actuators), :mod:`.sensors`
(and estimation), :mod:`.link`, :mod:`.output` (logging, visualization); the root
:class:`Scenario` with loading and overrides is in :mod:`.scenario`, scenarios by name in
:mod:`.names`.

:func:`load_scenario` reads the file with :mod:`tiltrotor_drake.experiments.schema` (YAML
syntax, duplicate keys, encoding and empty files are one-line errors with the file and
line), checks every key and type against the schema, builds the dataclasses and
:meth:`Scenario.validate` checks every field of every block, enabled or not, against its
rule, then the fields that depend on each other. Each mistake is one
:class:`~tiltrotor_drake.errors.ConfigError` (a ``ValueError``) naming the field:
``controller.horizon: expected an integer, got 'five'``,
``link.loss_probability: must be in [0, 1), got 1.5``.

Adding a field: declare it in its dataclass; a float is checked to be finite without
more ado; for a range, a vector length, a set of choices or a meaningful ``.inf`` add a
:class:`~tiltrotor_drake.experiments.schema.Rule` to the class's ``@rules(...)``
(``tests/test_fuzz_inputs.py`` then generates bad values for it). A field that moves
gets an ``@replaced(old="new.path")`` entry, so files that still set it are told where.

Overrides use dotted paths: ``--set controller.horizon=8``; values are parsed as YAML.
"""

from tiltrotor_drake.control.kinds import ControllerKind
from tiltrotor_drake.control.qp import QpBackend
from tiltrotor_drake.experiments.scenarios.arena import ArenaConfig
from tiltrotor_drake.experiments.scenarios.common import MIN_PERIOD, parse_enum
from tiltrotor_drake.experiments.scenarios.controller import (
    MAX_HORIZON,
    SAMPLE_TIME_RANGE,
    ControllerConfig,
    GovernorConfig,
    StateBoxConfig,
)
from tiltrotor_drake.experiments.scenarios.disturbances import DisturbanceConfig, Gust, StepDisturbance, table_4_steps
from tiltrotor_drake.experiments.scenarios.initial import InitialConfig
from tiltrotor_drake.experiments.scenarios.link import LinkConfig
from tiltrotor_drake.experiments.scenarios.names import (
    PACKAGED_SCENARIO_DIR,
    SOURCE_SCENARIO_DIR,
    find_scenario,
    list_scenarios,
    scenario_directories,
)
from tiltrotor_drake.experiments.scenarios.output import MAX_LOG_SAMPLES, LoggingConfig, VisualizationConfig
from tiltrotor_drake.experiments.scenarios.plant import ActuatorLimits, PlantConfig
from tiltrotor_drake.experiments.scenarios.scenario import (
    DEFAULT_WALL_TIME_LIMIT,
    Scenario,
    apply_overrides,
    chapter5_scenario,
    load_scenario,
    scenario_from_dict,
    yaml_error,
)
from tiltrotor_drake.experiments.scenarios.sensors import (
    CameraConfig,
    EncoderConfig,
    EstimationConfig,
    ImuConfig,
    PositionSensorConfig,
    SensorsConfig,
    SonarConfig,
)
from tiltrotor_drake.experiments.scenarios.trajectory import (
    CircleConfig,
    HelixConfig,
    HoverConfig,
    LemniscateConfig,
    TrajectoryConfig,
    WaypointsConfig,
)
from tiltrotor_drake.experiments.scenarios.uncertainty import UncertaintyConfig
from tiltrotor_drake.experiments.scenarios.vehicle import VehicleConfig
from tiltrotor_drake.systems.closed_loop import PlantModel

__all__ = [
    "DEFAULT_WALL_TIME_LIMIT", "MAX_HORIZON", "MAX_LOG_SAMPLES", "MIN_PERIOD", "PACKAGED_SCENARIO_DIR",
    "SAMPLE_TIME_RANGE", "SOURCE_SCENARIO_DIR", "ActuatorLimits", "ArenaConfig", "CameraConfig", "CircleConfig",
    "ControllerConfig", "ControllerKind", "DisturbanceConfig", "EncoderConfig", "EstimationConfig", "GovernorConfig",
    "Gust", "HelixConfig", "HoverConfig", "ImuConfig", "InitialConfig", "LemniscateConfig", "LinkConfig",
    "LoggingConfig", "PlantConfig", "PlantModel", "PositionSensorConfig", "QpBackend", "Scenario", "SensorsConfig",
    "SonarConfig", "StateBoxConfig", "StepDisturbance", "TrajectoryConfig", "UncertaintyConfig",
    "VehicleConfig", "VisualizationConfig", "WaypointsConfig", "parse_enum", "apply_overrides", "chapter5_scenario", "find_scenario",
    "list_scenarios", "load_scenario", "scenario_directories", "scenario_from_dict", "table_4_steps", "yaml_error",
]
