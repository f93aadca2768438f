"""The nominal design of one scenario: built once, handed to every part that needs it.

A scenario's controllers, reference source and diagram all work on the *nominal*
model (the controller does not know the simulated plant's ±30 % uncertainty).
:class:`NominalDesign` holds

* ``params`` — the nominal :class:`~tiltrotor_drake.model.params.TiltrotorParams`;
* ``equilibrium`` — its hover equilibrium (Table 2), solved once;
* ``weights`` — Σ_ρ, Σ_λ of (4.43–4.45) at that equilibrium (or a caller's, e.g. a tuned set);
* ``reference`` — the reference the error model is linearized along (``dissertation`` (2.60) or
  ``full_state``, the one the scenario flies);
* ``terminal_reference`` — the reference the terminal-cost LMI's vertex models are linearized along
  (default ``dissertation``: the polytope of Sec. 3.3 as printed; ``full_state``: the exact
  linearizations at the box's vertices, see the design page of the documentation for what it does
  to the tracking);
* ``error_model`` — the sampled, integral-augmented LTV error model at t_s (for ``full_state``,
  fitted over the dissertation's box; :meth:`NominalDesign.prediction_model` fits it over an MPC's
  own design box, the one its terminal cost is designed over);
* the MPC designs (prediction basis, terminal cost from the LMI, the robust LMI or Riccati, LQR
  fallback), built on first use and memoized per (kind, terminal weight, acceleration box, uncertainty);
* the terminal-cost designs of the LMI (3.47) they use, with where each came from
  (:meth:`NominalDesign.terminal_cost`, :meth:`NominalDesign.terminal_cost_record`).

It is plain math (no Drake systems); :mod:`tiltrotor_drake.systems.closed_loop` builds
one per scenario and passes it down.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tiltrotor_drake.control.linearization import (
    DEFAULT_ACCELERATION_BOX,
    SAMPLE_TIME,
    DiscreteErrorModel,
    Weights,
    default_weights,
)
from tiltrotor_drake.control.mpc import ControllerKind, MpcDesign, TerminalWeight, build_design
from tiltrotor_drake.control.mpc.design import DEFAULT_ROBUST_UNCERTAINTY
from tiltrotor_drake.control.terminal_cost import (
    PACKAGE_DATA_DIR,
    TerminalCostResult,
    TerminalCostSettings,
    cache_dir,
    cache_filename,
    solve_terminal_cost,
)
from tiltrotor_drake.model.equilibrium import Equilibrium, hover_equilibrium, validate_reference_kind
from tiltrotor_drake.model.params import TiltrotorParams

#: (lower, upper) of ẍ_r, ÿ_r, z̈_r [m/s²].
AccelerationBox = tuple[tuple[float, float], ...]


@dataclass(frozen=True, eq=False)
class NominalDesign:
    """Nominal parameters, equilibrium, weights, error model and (lazily) MPC designs.

    Build with :meth:`build`. Frozen: every field is computed once; the MPC designs are
    memoized in a private cache on first request (:meth:`mpc_design`).
    """

    params: TiltrotorParams
    equilibrium: Equilibrium
    weights: Weights
    error_model: DiscreteErrorModel
    reference: str = "dissertation"
    terminal_reference: str = "dissertation"
    _models: dict[AccelerationBox, DiscreteErrorModel] = field(default_factory=dict, repr=False, compare=False)
    _mpc_designs: dict[tuple[ControllerKind, TerminalWeight, AccelerationBox, float], MpcDesign] = field(
        default_factory=dict, repr=False, compare=False
    )
    _terminal_costs: dict[TerminalCostSettings, TerminalCostResult] = field(
        default_factory=dict, repr=False, compare=False
    )

    @classmethod
    def build(cls, params: TiltrotorParams | None = None, sample_time: float = SAMPLE_TIME,
              weights: Weights | None = None, reference: str = "dissertation",
              terminal_reference: str = "dissertation") -> NominalDesign:
        """Solve the equilibrium and linearize the plant of ``params`` along ``reference`` at t_s =
        ``sample_time`` [s] (the terminal cost's vertex models along ``terminal_reference``). ``weights``
        default to (4.43–4.45) with the vehicle's actuator capability
        (:func:`~tiltrotor_drake.control.linearization.default_weights`)."""
        params = params if params is not None else TiltrotorParams()
        if not isinstance(params, TiltrotorParams):
            raise ValueError(f"params must be a TiltrotorParams, got {type(params).__name__}")
        if weights is not None and not isinstance(weights, Weights):
            raise ValueError(f"weights must be a Weights, got {type(weights).__name__}")
        reference = validate_reference_kind(reference)
        terminal_reference = validate_reference_kind(terminal_reference)
        equilibrium = hover_equilibrium(params)
        weights = weights if weights is not None else default_weights(params)
        error_model = DiscreteErrorModel.build(params, sample_time, reference=reference)
        return cls(params, equilibrium, weights, error_model, reference, terminal_reference)

    def prediction_model(self, acceleration_box: AccelerationBox | None = None) -> DiscreteErrorModel:
        """The error model an MPC designed over ``acceleration_box`` predicts with (None: ±0.5 m/s²):
        :attr:`error_model` for ``dissertation`` (exact for any box), for ``full_state`` the basis
        fitted over that box (memoized)."""
        box = _box(acceleration_box)
        if self.reference == "dissertation" or box == DEFAULT_ACCELERATION_BOX:
            return self.error_model
        model = self._models.get(box)
        if model is None:
            model = freeze_arrays(DiscreteErrorModel.build(self.params, self.sample_time, self.error_model.method,
                                                           reference=self.reference, box=box))
            self._models[box] = model
        return model

    @property
    def sample_time(self) -> float:
        """t_s of the error model [s]."""
        return self.error_model.sample_time

    def mpc_design(self, kind: ControllerKind, terminal: TerminalWeight = TerminalWeight.LMI,
                   acceleration_box: AccelerationBox | None = None, uncertainty: float | None = None) -> MpcDesign:
        """The :class:`~tiltrotor_drake.control.mpc.MpcDesign` of ``kind`` (built once, then reused).

        ``acceleration_box``: the (lower, upper) reference accelerations ẍ_r, ÿ_r, z̈_r [m/s²] that the
        terminal-cost LMI is designed over (``terminal`` ``LMI`` or ``LMI_ROBUST`` only; None: the dissertation's
        ±0.5, (4.48)). ``uncertainty``: u of the ``LMI_ROBUST`` design (masses and inertias scaled by 1 ± u; None:
        :data:`~tiltrotor_drake.control.mpc.design.DEFAULT_ROBUST_UNCERTAINTY`).
        Raises :class:`~tiltrotor_drake.control.terminal_cost.TerminalCostError` when the LMI has no solution.
        """
        box = _box(acceleration_box)
        lmi = terminal in (TerminalWeight.LMI, TerminalWeight.LMI_ROBUST)
        u = _uncertainty(terminal, uncertainty)
        key = (kind, terminal, box if lmi else DEFAULT_ACCELERATION_BOX, u)
        design = self._mpc_designs.get(key)
        if design is None:
            result = self.terminal_cost(kind, box, u) if lmi else None  # solved once
            design = build_design(kind, self.params, weights=self.weights, terminal=terminal,
                                  model=self.prediction_model(key[2]), terminal_cost=result)
            freeze_arrays(design)
            self._mpc_designs[key] = design
        return design

    def terminal_settings(self, kind: ControllerKind, acceleration_box: AccelerationBox | None = None,
                          uncertainty: float = 0.0) -> TerminalCostSettings:
        """The settings of the terminal-cost design of ``kind`` over ``acceleration_box`` (None: ±0.5 m/s²), robust
        to masses and inertias scaled by 1 ± ``uncertainty`` (0: the nominal plant): the model kind, t_s,
        discretization and reference of the error model (those :func:`build_design` uses)."""
        return TerminalCostSettings(kind=kind.model_kind, acceleration_box=_box(acceleration_box),
                                    sample_time=self.error_model.sample_time, discretization=self.error_model.method,
                                    reference=self.terminal_reference, uncertainty=uncertainty)

    def terminal_cost(self, kind: ControllerKind, acceleration_box: AccelerationBox | None = None,
                      uncertainty: float = 0.0) -> TerminalCostResult:
        """The verified terminal-cost design of ``kind`` over ``acceleration_box``, robust to ``uncertainty`` (from
        the shipped designs, the user cache, or solved now and cached; memoized). Raises ``TerminalCostError`` when
        the LMI has no solution."""
        settings = self.terminal_settings(kind, acceleration_box, uncertainty)
        result = self._terminal_costs.get(settings)
        if result is None:
            result = freeze_arrays(solve_terminal_cost(self.params, self.weights, settings))
            self._terminal_costs[settings] = result
        return result

    def terminal_cost_record(self, kind: ControllerKind, acceleration_box: AccelerationBox | None = None,
                             uncertainty: float = 0.0) -> dict[str, Any]:
        """What a run records of its terminal cost: ``acceleration_box`` (3×[lower, upper] [m/s²]), ``source``
        (``shipped``: the package's design, ``cache``: the user cache, ``solved``: solved in this process),
        ``solve_time_s`` (of the solve that produced it) and ``file`` (where the design is stored, or None); for a
        robust design (``uncertainty`` > 0) also ``uncertainty``, ``vertex_count`` and ``largest_decrease`` (the
        largest decrease eigenvalue over the vertices, ≤ 0)."""
        settings = self.terminal_settings(kind, acceleration_box, uncertainty)
        result = self.terminal_cost(kind, acceleration_box, uncertainty)
        path = result.from_cache
        source = "solved" if path is None else ("shipped" if path.parent == PACKAGE_DATA_DIR else "cache")
        if path is None:  # solved now: written to the user cache (unless that failed)
            path = cache_dir() / cache_filename(settings, result.key)
        record = {"acceleration_box": [list(row) for row in settings.acceleration_box], "source": source,
                  "solve_time_s": float(result.solve_time_s), "file": str(path) if path.is_file() else None}
        if settings.uncertainty > 0:
            v = result.verification
            record.update(uncertainty=settings.uncertainty, vertex_count=v.vertex_count,
                          largest_decrease=v.largest_decrease)
        return record

    @classmethod
    def cached(cls, params: TiltrotorParams, sample_time: float = SAMPLE_TIME, weights: Weights | None = None,
               reference: str = "dissertation", terminal_reference: str = "dissertation") -> NominalDesign:
        """:meth:`build`, memoized per process on (``params``, ``sample_time``, ``weights``, ``reference``,
        ``terminal_reference``).

        A sweep's cases share the nominal model (the uncertainty acts on the plant only),
        so a worker builds it, and each MPC design, once. Shared designs are immutable:
        every array they hold is made read-only (:func:`freeze_arrays`); a write raises.
        """
        weights_key = None if weights is None else weights.as_vector().tobytes()
        key = (params, float(sample_time), weights_key, reference, terminal_reference)
        design = _CACHE.get(key)
        if design is None:
            design = freeze_arrays(cls.build(params, sample_time, weights, reference, terminal_reference))
            if len(_CACHE) >= _CACHE_SIZE:
                _CACHE.clear()
            _CACHE[key] = design
        return design


def _uncertainty(terminal: TerminalWeight, uncertainty: float | None) -> float:
    """u of the terminal-cost design of ``terminal`` (0 unless ``LMI_ROBUST``; its default when None)."""
    if terminal is not TerminalWeight.LMI_ROBUST:
        return 0.0
    return DEFAULT_ROBUST_UNCERTAINTY if uncertainty is None else float(uncertainty)


def _box(acceleration_box: AccelerationBox | None) -> AccelerationBox:
    """``acceleration_box`` as a tuple of (float, float) pairs (None: the dissertation's ±0.5 m/s²)."""
    if acceleration_box is None:
        return DEFAULT_ACCELERATION_BOX
    return tuple((float(lo), float(hi)) for lo, hi in acceleration_box)


#: NominalDesign.cached: (params, t_s, weights, reference, terminal reference) → design; a few entries (sweeps
#: vary the plant, not the nominal).
_CACHE: dict[tuple[TiltrotorParams, float, bytes | None, str, str], NominalDesign] = {}
_CACHE_SIZE = 8


def freeze_arrays(obj, _seen=None):
    """Make every numpy array reachable through ``obj``'s dataclass fields, tuples, lists and
    dicts read-only, in place; returns ``obj``."""
    seen = set() if _seen is None else _seen
    if id(obj) in seen:
        return obj
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        obj.flags.writeable = False
    elif dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        for f in dataclasses.fields(obj):
            freeze_arrays(getattr(obj, f.name), seen)
    elif isinstance(obj, tuple | list):
        for item in obj:
            freeze_arrays(item, seen)
    elif isinstance(obj, dict):
        for item in obj.values():
            freeze_arrays(item, seen)
    return obj
