"""``tiltrotor vehicle``: a vehicle's parameters and hover equilibrium (Table 2's quantities), and its SDF.

:func:`load_vehicle` takes the vehicle of a scenario (file or embedded name) or of a vehicle
file (a YAML mapping of the ``vehicle`` block's fields); :func:`vehicle_report` formats it.
"""

from __future__ import annotations

import pathlib

from tiltrotor_drake.errors import ConfigError
from tiltrotor_drake.experiments.scenarios import find_scenario, load_scenario, scenario_from_dict
from tiltrotor_drake.experiments.scenarios.vehicle import VehicleConfig, resolve_vehicle
from tiltrotor_drake.experiments.schema import load_yaml_file
from tiltrotor_drake.model.equilibrium import TABLE_2, hover_equilibrium
from tiltrotor_drake.model.params import TiltrotorParams, implausible_inertias

#: Units of the parameters in :func:`vehicle_report`.
_UNITS = {"m": "kg", "d": "m", "I": "kg·m²", "beta": "rad", "cable_length": "m", "gravity": "m/s²",
          "drag_ratio": "m", "friction": "N·s/m, N·m·s/rad", "thrust_max": "N", "torque_max": "N·m"}


def load_vehicle(path: str | pathlib.Path | None) -> TiltrotorParams:
    """The vehicle of a scenario (file or embedded name) or of a vehicle file (a mapping of vehicle fields);
    None: Table 1's."""
    if path is None:
        return TiltrotorParams()
    path = find_scenario(path)
    data = load_yaml_file(path, "vehicle or scenario")
    if isinstance(data, dict) and data and set(data) <= set(VehicleConfig.__dataclass_fields__):
        try:
            return scenario_from_dict(resolve_vehicle({"vehicle": data}, path.parent)).vehicle.validate()
        except ConfigError as err:
            raise ConfigError(f"{path.name}: {str(err).removeprefix('vehicle.')}") from None
    return load_scenario(path).vehicle.validate()


def vehicle_report(params: TiltrotorParams) -> str:
    """The vehicle's parameters and its hover equilibrium next to Table 2, as text."""
    def fmt(value) -> str:
        if isinstance(value, tuple) and value and isinstance(value[0], tuple):  # a 3×3 inertia
            diagonal = [value[i][i] for i in range(3)]
            products = [value[0][1], value[0][2], value[1][2]]
            text = "diag " + " ".join(f"{v:.6g}" for v in diagonal)
            return text + ("" if not any(products) else ", products " + " ".join(f"{v:.6g}" for v in products))
        if isinstance(value, tuple):
            return " ".join(f"{v:.6g}" for v in value)
        return f"{value:.6g}"

    lines = [f"Vehicle{f' from {params.source_sdf}' if params.source_sdf else ''}: total mass {params.total_mass:.6g} kg"]
    for name in ("m1", "m2", "m3", "m4", "d1", "d2", "d3", "I1", "I2", "I3", "I4", "beta", "cable_length",
                 "gravity", "drag_ratio", "friction", "thrust_max", "torque_max"):
        unit = _UNITS.get(name, _UNITS.get(name[0], ""))
        lines.append(f"  {name:13s} {fmt(getattr(params, name))} [{unit}]")
    bad = implausible_inertias(params)
    if bad:
        lines.append(f"  note: {', '.join(bad)} fail the triangle inequality (no rigid body has them)")
    eq = hover_equilibrium(params)
    lines.append(f"Hover equilibrium (2.56); residual {eq.residual:.1e}; thrust/weight "
                 f"{(eq.f_r + eq.f_l) / (params.total_mass * params.gravity):.5f}")
    lines.append(f"  {'':10s} {'this vehicle':>14s} {'Table 2':>14s}")
    units = {"f_r": "N", "f_l": "N", "tau_r": "N·m", "tau_l": "N·m"}
    for key, value in eq.as_dict().items():
        lines.append(f"  {key:10s} {value:14.7g} {TABLE_2[key]:14.7g} {units.get(key, 'rad')}")
    return "\n".join(lines)
