"""The nominal design of one scenario: built once, handed to every part that needs it.

A scenario's controllers, reference source and diagram all work on the *nominal*
model (the controller does not know the simulated plant's ±30 % uncertainty). Before
this object each of them re-solved the hover equilibrium and re-linearized the plant;
now :class:`NominalDesign` holds

* ``params`` — the nominal :class:`~tiltrotor_drake.model.params.TiltrotorParams`;
* ``equilibrium`` — its hover equilibrium (Table 2), solved once;
* ``weights`` — Σ_ρ, Σ_λ of (4.43–4.45) at that equilibrium;
* ``error_model`` — the sampled, integral-augmented LTV error model at t_s;
* the MPC designs (prediction basis, terminal cost from the LMI or Riccati, LQR
  fallback), built on first use and memoized per (kind, terminal weight).

It is plain math (no Drake systems); :mod:`tiltrotor_drake.systems.closed_loop` builds
one per scenario and passes it down.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from tiltrotor_drake.control.linearization import SAMPLE_TIME, DiscreteErrorModel, Weights
from tiltrotor_drake.control.mpc import ControllerKind, MpcDesign, TerminalWeight, build_design
from tiltrotor_drake.model.equilibrium import Equilibrium, hover_equilibrium
from tiltrotor_drake.model.params import TiltrotorParams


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
    _mpc_designs: dict[tuple[ControllerKind, TerminalWeight], MpcDesign] = field(
        default_factory=dict, repr=False, compare=False
    )

    @classmethod
    def build(cls, params: TiltrotorParams | None = None, sample_time: float = SAMPLE_TIME) -> NominalDesign:
        """Solve the equilibrium and linearize the plant of ``params`` at t_s = ``sample_time`` [s]."""
        params = params if params is not None else TiltrotorParams()
        if not isinstance(params, TiltrotorParams):
            raise ValueError(f"params must be a TiltrotorParams, got {type(params).__name__}")
        equilibrium = hover_equilibrium(params)
        weights = Weights.dissertation(equilibrium)
        error_model = DiscreteErrorModel.build(params, sample_time)
        return cls(params, equilibrium, weights, error_model)

    @property
    def sample_time(self) -> float:
        """t_s of the error model [s]."""
        return self.error_model.sample_time

    def mpc_design(self, kind: ControllerKind, terminal: TerminalWeight = TerminalWeight.LMI) -> MpcDesign:
        """The :class:`~tiltrotor_drake.control.mpc.MpcDesign` of ``kind`` (built once, then reused)."""
        key = (kind, terminal)
        design = self._mpc_designs.get(key)
        if design is None:
            design = build_design(kind, self.params, weights=self.weights, terminal=terminal, model=self.error_model)
            freeze_arrays(design)
            self._mpc_designs[key] = design
        return design

    @classmethod
    def cached(cls, params: TiltrotorParams, sample_time: float = SAMPLE_TIME) -> NominalDesign:
        """:meth:`build`, memoized per process on (``params``, ``sample_time``).

        A sweep's cases share the nominal model (the uncertainty acts on the plant only),
        so a worker builds it, and each MPC design, once. Shared designs are immutable:
        every array they hold is made read-only (:func:`freeze_arrays`); a write raises.
        """
        key = (params, float(sample_time))
        design = _CACHE.get(key)
        if design is None:
            design = freeze_arrays(cls.build(params, sample_time))
            if len(_CACHE) >= _CACHE_SIZE:
                _CACHE.clear()
            _CACHE[key] = design
        return design


#: NominalDesign.cached: (params, t_s) → design; a few entries (sweeps vary the plant, not the nominal).
_CACHE: dict[tuple[TiltrotorParams, float], NominalDesign] = {}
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
