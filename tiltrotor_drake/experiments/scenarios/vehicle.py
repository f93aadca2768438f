"""The ``vehicle`` block: a user's tilt-rotor of Table 1's layout (every Table 1 parameter, or an SDF).

``vehicle:`` is a mapping, or the path of a YAML file holding one (relative to the scenario
file). Every field left out keeps Table 1's value. ``vehicle: {sdf: FILE}`` reads the masses,
inertias and offsets from an SDF of the layout of ``tiltrotor.sdf`` through Drake's parser
(:mod:`tiltrotor_drake.systems.vehicle_sdf`); the multibody twin is then that file.

The controllers' model (equilibrium, error model, weights, terminal cost) is this vehicle;
the ``uncertainty`` block scales the *simulated* plant's copy of it.
"""

from __future__ import annotations

import functools
import math
import pathlib
from dataclasses import dataclass
from typing import Any

from tiltrotor_drake.errors import ConfigError
from tiltrotor_drake.experiments.schema import NONNEGATIVE, POSITIVE, Rule, between, load_yaml_file, rules, vector
from tiltrotor_drake.model.params import TiltrotorParams, warn_implausible_inertias

_INERTIA = Rule(min_length=3, note="3 principal moments, or ixx, iyy, izz, ixy, ixz, iyz")
_INERTIAS = ("I1", "I2", "I3", "I4")
#: Fields the SDF gives; the block may not set them beside ``sdf``.
SDF_FIELDS: tuple[str, ...] = (
    "m1", "m2", "m3", "m4", "d1", "d2", "d3", *_INERTIAS, "beta", "cable_length", "friction")


@rules(m1=POSITIVE, m2=POSITIVE, m3=POSITIVE, m4=POSITIVE, d1=vector(3), d2=vector(3), d3=vector(3),
       I1=_INERTIA, I2=_INERTIA, I3=_INERTIA, I4=_INERTIA,
       beta=between(-0.5 * math.pi, 0.5 * math.pi, low_open=True, high_open=True), cable_length=POSITIVE,
       gravity=POSITIVE, friction=vector(10, item=NONNEGATIVE), thrust_max=POSITIVE, torque_max=POSITIVE)
@dataclass
class VehicleConfig:
    """The vehicle (Table 1's layout; null fields keep Table 1's value).

    Attributes
    ----------
    sdf : path of an SDF file of the layout of ``tiltrotor.sdf`` (relative to the scenario file);
        it gives m1…m4, d1…d3, I1…I4, beta, cable_length and the joint damping (friction 6–9).
    m1, m2, m3, m4 : masses of the main body, right rotor, left rotor and load [kg], positive.
    d1, d2, d3 : centres of mass of the body and the rotors in the body frame B [m] (3 each).
    I1, I2, I3, I4 : inertias about each body's centre of mass in its own frame [kg·m²]:
        3 principal moments, or the 6 entries ixx, iyy, izz, ixy, ixz, iyz; symmetric positive
        definite. One that fails the triangle inequality is flown with a warning.
    beta : lateral inclination of the rotors [rad], in (−π/2, π/2).
    cable_length : length l of the rod from the origin of B to the load [m], positive.
    gravity : g [m/s²], positive.
    drag_ratio : k_τ/b, propeller drag torque per unit thrust [m].
    friction : the 10 viscous friction coefficients μ of (2.59), coordinate order
        [N·s/m on x, y, z; N·m·s/rad on the angles], non-negative.
    thrust_max, torque_max : the largest thrust of one rotor [N] and torque of one tilt servo [N·m]
        the vehicle can give (Table 1's: 17 N, 2 N·m); the input weights of (4.43) scale with them.
        The saturation of a run is the ``actuators`` block (set it to the same values to fly at
        the vehicle's limits).
    """

    sdf: str | None = None
    m1: float | None = None
    m2: float | None = None
    m3: float | None = None
    m4: float | None = None
    d1: list[float] | None = None
    d2: list[float] | None = None
    d3: list[float] | None = None
    I1: list[float] | None = None
    I2: list[float] | None = None
    I3: list[float] | None = None
    I4: list[float] | None = None
    beta: float | None = None
    cable_length: float | None = None
    gravity: float | None = None
    drag_ratio: float | None = None
    friction: list[float] | None = None
    thrust_max: float | None = None
    torque_max: float | None = None

    def is_table_1(self) -> bool:
        """Whether no field is set (the vehicle is Table 1's)."""
        return all(getattr(self, name) is None for name in self.__dataclass_fields__)

    def params(self) -> TiltrotorParams:
        """The vehicle's :class:`TiltrotorParams` (a ConfigError naming the field when it is not a vehicle)."""
        set_fields = {name: getattr(self, name) for name in self.__dataclass_fields__
                      if name != "sdf" and getattr(self, name) is not None}
        for name in _INERTIAS:
            if name in set_fields:
                set_fields[name] = _inertia(name, set_fields[name])
        if self.sdf is None:
            return _params(**set_fields)
        clash = [name for name in SDF_FIELDS if name in set_fields]
        if clash:
            raise ConfigError(f"vehicle.{clash[0]}: given by vehicle.sdf (set it in the SDF file)")
        path = pathlib.Path(self.sdf)
        try:
            mtime = path.stat().st_mtime_ns
        except OSError:
            raise ConfigError(f"vehicle.sdf: no such file {self.sdf!r}") from None
        return _read_sdf(str(path.resolve()), mtime, tuple(sorted(set_fields.items())))

    def validate(self) -> TiltrotorParams:
        """:meth:`params`, with a one-line warning when a set inertia fails the triangle inequality."""
        params = self.params()
        given = _INERTIAS if self.sdf is not None else tuple(n for n in _INERTIAS if getattr(self, n) is not None)
        if given:
            warn_implausible_inertias(params, "vehicle.sdf" if self.sdf is not None else "vehicle", only=given)
        return params


def _inertia(name: str, values: list[float]) -> tuple[tuple[float, float, float], ...]:
    if len(values) == 3:
        xx, yy, zz = values
        xy = xz = yz = 0.0
    elif len(values) == 6:
        xx, yy, zz, xy, xz, yz = values
    else:
        raise ConfigError(f"vehicle.{name}: must have 3 entries (principal moments) or 6 (ixx, iyy, izz, ixy, ixz, "
                          f"iyz), got {len(values)}")
    return ((xx, xy, xz), (xy, yy, yz), (xz, yz, zz))


def _params(**fields: Any) -> TiltrotorParams:
    try:
        return TiltrotorParams(**fields)
    except ValueError as err:
        name, _, message = str(err).removeprefix("TiltrotorParams.").partition(" ")
        raise ConfigError(f"vehicle.{name}: {message}") from None


@functools.lru_cache(maxsize=8)
def _read_sdf(path: str, mtime_ns: int, others: tuple[tuple[str, Any], ...]) -> TiltrotorParams:
    """The SDF's parameters (memoized per file version: validation asks for them more than once)."""
    from tiltrotor_drake.systems.vehicle_sdf import ReadVehicleSdf

    del mtime_ns  # part of the key only
    try:
        return ReadVehicleSdf(path, _params(**dict(others)))
    except ValueError as err:
        raise ConfigError(f"vehicle.sdf: {err}") from None


def resolve_vehicle(data: dict[str, Any], base_dir: pathlib.Path | str | None = None) -> dict[str, Any]:
    """``data`` (a raw scenario) with ``vehicle: FILE`` replaced by that file's mapping and ``vehicle.sdf``
    made absolute; relative paths are taken from ``base_dir`` (default: the working directory), a
    vehicle file's ``sdf`` from that file's directory. ``data`` itself is not changed."""
    vehicle = data.get("vehicle") if isinstance(data, dict) else None
    if vehicle is None or not isinstance(vehicle, (str, dict)):
        return data
    base = pathlib.Path(base_dir) if base_dir is not None else pathlib.Path.cwd()
    if isinstance(vehicle, str):
        path = base / vehicle
        vehicle = load_yaml_file(path, "vehicle")
        if not isinstance(vehicle, dict):
            raise ConfigError(f"vehicle: the file {str(path)!r} must hold a mapping of vehicle fields")
        base = path.parent
    sdf = vehicle.get("sdf")
    if isinstance(sdf, str):
        vehicle = {**vehicle, "sdf": str((base / sdf).resolve())}
    return {**data, "vehicle": vehicle}
