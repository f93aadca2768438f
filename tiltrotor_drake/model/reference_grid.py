"""The reference vector (x_sr, u_r, a_r) along a controller's sample grid, computed in chunks.

Layout of the 27-entry reference vector (the ``reference`` port of
:class:`~tiltrotor_drake.systems.reference.ReferenceSource`, which imports these slices):

===========  =======  ==========================================================
slice        size     content
===========  =======  ==========================================================
0:20         20       reference state x_sr (2.60), order of (2.53) [m, rad, m/s, rad/s]
20:24        4        reference input u_r (2.61) (f_r, f_l [N], τ_r, τ_l [N·m])
24:27        3        reference acceleration (ẍ_r, ÿ_r, z̈_r) [m/s²]
===========  =======  ==========================================================

A sampled controller reads the reference at t_k = k·t_s only (and an MPC also at k+1…k+N).
:class:`ReferenceGrid` computes those rows ``chunk`` samples at a time: the trajectory in one
vectorized pass (:func:`~tiltrotor_drake.model.trajectories.evaluate_many`) and u_r of (2.61)
for the whole chunk in one numba kernel, instead of a Python evaluation per sample. The
numbers are those of :func:`~tiltrotor_drake.model.equilibrium.reference_input` to rounding.

Two references (``reference``, :data:`~tiltrotor_drake.model.equilibrium.REFERENCE_KINDS`):

- ``dissertation``: (2.60–2.61), the attitude, rotor tilts and load angles held at hover
  (Table 2), x, y, z, ψ from the trajectory and u_r by the pseudo-inverse of B.
- ``full_state``: φ_r, θ_r, α_r, α_l, γ₁, γ₂ and u_r solve the square balance
  B(q)·u = M(q)·q̈ + C(q, q̇)·q̇ + μ·q̇ + G(q) with x, y, z, ψ, their rates and accelerations
  from the trajectory (:func:`full_state_reference`), so that the reference tilts with the
  trajectory's acceleration; their rates come from the implicit function theorem along the
  trajectory (:func:`~tiltrotor_drake.model._reference_kernel.full_state_rows`).
"""

from __future__ import annotations

import math
import sys

import numpy as np
from numpy.typing import NDArray

from tiltrotor_drake.model import dynamics
from tiltrotor_drake.model._reference_kernel import full_state_rows, reference_inputs
from tiltrotor_drake.model.equilibrium import Equilibrium, hover_equilibrium, validate_reference_kind
from tiltrotor_drake.model.params import TiltrotorParams
from tiltrotor_drake.model.trajectories import Trajectory, TrajectorySamples, evaluate_many

#: Slice of the reference state x_sr (20) in the reference vector.
REFERENCE_STATE: slice = slice(0, dynamics.NX)
#: Slice of the reference input u_r (4).
REFERENCE_INPUT: slice = slice(dynamics.NX, dynamics.NX + dynamics.NU)
#: Slice of the reference acceleration (ẍ_r, ÿ_r, z̈_r) (3).
REFERENCE_ACCELERATION: slice = slice(dynamics.NX + dynamics.NU, dynamics.NX + dynamics.NU + 3)
#: Size of the reference vector.
REFERENCE_SIZE: int = dynamics.NX + dynamics.NU + 3
#: Half-width [s] of the trajectory samples around t whose balances give ∂F/∂t of the full-state rates.
TRAJECTORY_STEP: float = 1e-4
#: Largest balance residual [N, N·m] that :func:`full_state_reference` accepts.
BALANCE_TOLERANCE: float = 1e-8


def _packed(s: TrajectorySamples) -> NDArray[np.float64]:
    """(n, 12): position, velocity, acceleration, ψ, ψ̇, ψ̈ (the samples of the full-state kernel)."""
    return np.ascontiguousarray(np.column_stack(
        [s.position, s.velocity, s.acceleration, s.yaw, s.yaw_rate, s.yaw_acceleration]), dtype=float)


#: Said once on stderr when the full-state reference kernel has no on-disk cache yet (no silent wait).
FULL_STATE_COMPILE_MESSAGE = ("tiltrotor_drake: compiling the full-state reference kernel once (about half a minute); "
                              "cached afterwards")
_announced = False


def _announce_full_state_compile() -> bool:
    """Print :data:`FULL_STATE_COMPILE_MESSAGE` once per process when :func:`full_state_rows` is not cached; True
    if printed."""
    global _announced
    from tiltrotor_drake.model.kernel import has_cache_index

    if _announced or has_cache_index(full_state_rows):
        return False
    _announced = True
    print(FULL_STATE_COMPILE_MESSAGE, file=sys.stderr, flush=True)
    return True


def full_state_reference(trajectory: Trajectory, times, params: TiltrotorParams | None = None,
                         equilibrium: Equilibrium | None = None,
                         out: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """The full-state reference at ``times`` [s]: (n, 24) rows of x_r (20) and u_r (4).

    φ_r, θ_r, α_r, α_l, γ₁, γ₂ and u_r = (f_r, f_l, τ_r, τ_l) solve the square system of the
    hover equilibrium (2.56) with the inertial terms: B(q)·u = M(q)·q̈ + C(q, q̇)·q̇ + μ·q̇ + G(q),
    x, y, z, ψ and their derivatives from the trajectory, the solved angles held (a balance
    that is exact along a constant acceleration and heading rate). Their rates φ̇_r, … are
    ż = −J⁻¹·∂F/∂t (the implicit function theorem), with ∂F/∂t from the trajectory at
    t ± :data:`TRAJECTORY_STEP` (t − step clipped at 0). At rest it is the hover equilibrium.
    ``out`` (n, ≥ 24) receives the rows in its first 24 columns when given.
    Raises ``RuntimeError`` if the balance is not met (a reference the vehicle cannot hold).
    """
    params = params if params is not None else TiltrotorParams()
    equilibrium = equilibrium if equilibrium is not None else hover_equilibrium(params)
    t = np.asarray(times, dtype=float).reshape(-1)
    t_minus = np.maximum(t - TRAJECTORY_STEP, 0.0)
    t_plus = t + TRAJECTORY_STEP
    now = _packed(evaluate_many(trajectory, t))
    plus, minus = _packed(evaluate_many(trajectory, t_plus)), _packed(evaluate_many(trajectory, t_minus))
    rows = out if out is not None else np.empty((t.shape[0], dynamics.NX + dynamics.NU))
    z0 = np.array([equilibrium.phi, equilibrium.theta, equilibrium.alpha_r, equilibrium.alpha_l,
                   equilibrium.gamma_1, equilibrium.gamma_2, *equilibrium.u])
    _announce_full_state_compile()
    worst = full_state_rows(rows, now, plus, minus, t_plus - t_minus, z0,
                            np.asarray(params.as_vector(), dtype=float), np.asarray(params.friction, dtype=float))
    if not (worst <= BALANCE_TOLERANCE):
        raise RuntimeError(f"full-state reference: no static balance found (residual {worst:.3g} N)")
    return rows


class ReferenceGrid:
    """The reference vector (27) at t_k = k·t_s, k = 0, 1, …, kept ``chunk`` rows at a time.

    :meth:`rows` (k, count) returns rows k…k+count−1; when they are not all stored, the
    store is rolled to start at k (the rows it already holds from k on are kept) and filled
    up to k + max(chunk, count). Memory stays at max(chunk, largest count) rows however long
    the run; a run that goes forward computes each row once. Rows are a pure function of k:
    the grid assumes that the trajectory does not change while it is used (a trajectory
    changed by a person at a slider must be evaluated per call instead).

    Parameters
    ----------
    trajectory : anything with ``evaluate(t)`` (``evaluate_many(times)`` is used when present).
    params : the parameters of u_r (2.61) (the nominal model).
    equilibrium : the hover equilibrium that fixes the constant reference angles.
    sample_time : t_s [s] of the grid.
    chunk : rows computed at a time (default 256, ≈ 3 s at t_s = 12 ms).
    reference : ``dissertation`` ((2.60–2.61), default) or ``full_state``
        (:func:`full_state_reference`).
    """

    def __init__(self, trajectory: Trajectory, params: TiltrotorParams, equilibrium: Equilibrium,
                 sample_time: float, chunk: int = 256, reference: str = "dissertation") -> None:
        if not hasattr(trajectory, "evaluate"):
            raise ValueError(f"trajectory must have evaluate(t), got {type(trajectory).__name__}")
        sample_time = float(sample_time)
        if not (math.isfinite(sample_time) and sample_time > 0.0):
            raise ValueError(f"sample_time must be positive, got {sample_time}")
        if isinstance(chunk, bool) or not isinstance(chunk, int | np.integer) or chunk < 1:
            raise ValueError(f"chunk must be a positive integer, got {chunk!r}")
        self.trajectory, self.params, self.equilibrium = trajectory, params, equilibrium
        self.sample_time, self.chunk = sample_time, int(chunk)
        self.reference = validate_reference_kind(reference)
        self._p = np.asarray(params.as_vector(), dtype=float)
        self._mu = np.asarray(params.friction, dtype=float)
        self._rest = equilibrium.state((0.0, 0.0, 0.0))  # the equilibrium angles, at rest
        self._store = np.empty((0, REFERENCE_SIZE))
        self._store.flags.writeable = False
        self._start = self._stop = 0  # rows k = start … stop−1 are _store[0 : stop − start]

    @property
    def stored_rows(self) -> int:
        """Rows held in memory (the store's capacity)."""
        return int(self._store.shape[0])

    def index(self, t: float) -> int | None:
        """k with k·t_s == ``t`` exactly (a sample time of the grid), else None (also for t < 0)."""
        if not math.isfinite(t):
            return None
        k = round(t / self.sample_time)
        if k >= 0 and k * self.sample_time == t:
            return k
        return None

    def row(self, k: int) -> NDArray[np.float64]:
        """The reference vector (27) at t = k·t_s: a read-only view, valid until the store rolls."""
        if not self._start <= k < self._stop:
            self._fill(k, 1)
        return self._store[k - self._start]

    def rows(self, k: int, count: int) -> NDArray[np.float64]:
        """Rows k…k+count−1 (count, 27): a read-only view, valid until the store rolls."""
        if not (self._start <= k and k + count <= self._stop):
            self._fill(k, count)
        i = k - self._start
        return self._store[i:i + count]

    def horizon(self, k: int, N: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(x_r(k+1…k+N) (N, 20), a_r(k…k+N−1) (N, 3)), copies: an MPC's horizon reference at sample k."""
        rows = self.rows(k, N + 1)
        return rows[1:, REFERENCE_STATE].copy(), rows[:-1, REFERENCE_ACCELERATION].copy()

    # ---------------------------------------------------------------- the store
    def _fill(self, k: int, count: int) -> None:
        if k < 0 or count < 1:
            raise ValueError(f"grid rows start at k >= 0 and count >= 1, got k = {k}, count = {count}")
        n = max(self.chunk, count)
        old = self._store
        store = old if old.shape[0] >= n else np.empty((n, REFERENCE_SIZE))
        store.flags.writeable = True
        keep = 0
        if self._start <= k < self._stop:  # roll: the rows already held from k on move to the front
            keep = min(self._stop - k, n)
            store[:keep] = old[k - self._start:k - self._start + keep]
        self._compute(store[keep:n], k + keep)
        store.flags.writeable = False
        self._store, self._start, self._stop = store, k, k + n

    def _compute(self, block: NDArray[np.float64], k0: int) -> None:
        """Rows k0…k0+len(block)−1 into ``block``: x_sr (2.60), u_r (2.61), a_r."""
        m = block.shape[0]
        if m == 0:
            return
        times = np.arange(k0, k0 + m) * self.sample_time
        if self.reference == "full_state":
            full_state_reference(self.trajectory, times, self.params, self.equilibrium, out=block)
            block[:, REFERENCE_ACCELERATION] = evaluate_many(self.trajectory, times).acceleration
            return
        s = evaluate_many(self.trajectory, times)
        x_r = block[:, REFERENCE_STATE]
        x_r[:] = self._rest
        x_r[:, 0:3] = s.position
        x_r[:, 5] = s.yaw
        x_r[:, 10:13] = s.velocity
        x_r[:, 15] = s.yaw_rate
        qdd = np.zeros((m, dynamics.NQ))
        qdd[:, 0:3] = s.acceleration
        qdd[:, 5] = s.yaw_acceleration
        reference_inputs(block, qdd, self._p, self._mu)
        block[:, REFERENCE_ACCELERATION] = s.acceleration
