"""I-SSMPC and NI-SSMPC as sampled Drake controllers (zero-order hold at t_s).

The math is in :mod:`tiltrotor_drake.control.mpc`; this module only wires it: it reads
the plant state and the reference, keeps the controller's memory in the Context's
discrete state, and holds the input between samples.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem

from tiltrotor_drake.control import heading
from tiltrotor_drake.control.kinds import ControllerKind
from tiltrotor_drake.control.mpc import LOG_FIELDS, N_INPUT, N_PHYSICAL, IncrementalMpc, NonIncrementalMpc
from tiltrotor_drake.control.sampled import SampledMpc
from tiltrotor_drake.model.equilibrium import Equilibrium, hover_equilibrium, reference_state, validate_reference_kind
from tiltrotor_drake.model.params import TiltrotorParams
from tiltrotor_drake.model.reference_grid import ReferenceGrid, full_state_reference
from tiltrotor_drake.model.trajectories import Trajectory, evaluate_many
from tiltrotor_drake.systems.reference import (
    REFERENCE_ACCELERATION,
    REFERENCE_SIZE,
    REFERENCE_STATE,
)

#: Indices of x, y, z and ψ, and of their rates, in the 20-state vector (2.53).
_POSITION = np.array([0, 1, 2])
_VELOCITY = np.array([10, 11, 12])


def extrapolate_reference(
    x_r: NDArray[np.float64], a_r: NDArray[np.float64], sample_time: float, horizon: int
) -> NDArray[np.float64]:
    """x_r(k+1…k+N) (N, 20) from x_r(k) and a constant acceleration a_r (3) [m/s²].

    Positions advance by v·τ + ½a·τ², velocities by a·τ (τ = i·t_s); the other states
    of the reference (2.60) are held (ψ advances with its rate).
    """
    tau = sample_time * np.arange(1, horizon + 1)[:, None]
    out = np.tile(x_r, (horizon, 1))
    out[:, _POSITION] += x_r[_VELOCITY] * tau + 0.5 * a_r * tau**2
    out[:, _VELOCITY] += a_r * tau
    out[:, 5] += x_r[15] * tau[:, 0]
    return out


class MpcController(LeafSystem):
    """A sampled I-SSMPC or NI-SSMPC controller.

    Inputs
    ------
    state : 20
        Plant state x_s (2.53) [m, rad, m/s, rad/s].
    reference : 27
        The :class:`~tiltrotor_drake.systems.reference.ReferenceSource` layout: x_r (20),
        u_r (4) [N, N·m], a_r (3) [m/s²].

    Outputs
    -------
    control : 4
        u = (f_r, f_l, τ_r, τ_l) [N, N, N·m, N·m], held between samples.
    mpc_log : 10
        Per-sample log in the order of :data:`~tiltrotor_drake.control.mpc.LOG_FIELDS`
        (solve time [s], backend code, QP status, iterations, active constraints,
        fallback level, cost, soft-QP status, predicted violation, relaxed state rows), held
        between samples.
        The solve time is the MPC step's (``mpc.solve``) on the Python path and the whole
        one-call sample's (heading frame, QP, memory) when the sample kernel ran.
    mpc_prediction : 3·N
        Predicted positions x_r(k+i) + x̃(k+i) of the applied plan, i = 1…N, as
        [x, y, z] per sample [m] (the reference positions on fallback levels 2–3).

    State
    -----
    Discrete, updated every t_s (offset 0): group 0 the held input u (4); group 1 the
    memory (:class:`~tiltrotor_drake.control.memory.MemoryLayout`: ξ, ũ(k−1), the plan and its
    age, the governor's offset); group 2 the log; group 3 the predicted positions.

    The MPC is given the error to the governed reference (``governor``; the true reference
    while the error is inside its bounds) in the frame of that reference's heading ψ_r:
    positions, velocities, ξ and a_r rotated by R_z(−ψ_r), angle errors wrapped, the horizon
    reference in the same frame. The ψ = 0 design then holds at any heading, the state box
    bounds φ, θ, α, γ and the heading *error*, not ψ itself (:mod:`tiltrotor_drake.control.heading`),
    and the arena stays in the world frame. The sample itself is
    :meth:`~tiltrotor_drake.control.sampled.SampledMpc.sample`; this system evaluates the ports, the
    horizon reference and the discrete state around it.

    Parameters
    ----------
    mpc : IncrementalMpc or NonIncrementalMpc
        The controller math (its settings give t_s, N, M).
    initial_input : 4 floats, optional
        u held before the first sample [N, N·m] (default zeros; the first sample is at
        t = 0). ũ(−1) starts at 0: the first I-SSMPC move is taken from u_r(0).
    trajectory : Trajectory, optional
        When given, the reference over the horizon (x_r(k+i) for the moving state bounds,
        a_r(k+j) for the time-varying prediction) is sampled from it; otherwise it is
        extrapolated from the ``reference`` input with a constant acceleration.
    equilibrium : Equilibrium, optional
        The hover equilibrium that fixes the constant reference angles (needed with
        ``trajectory``; default: that of the default parameters).
    governor : ReferenceGovernor, optional
        The bound on the error handed to the MPC (default: no bounds).
    reference_grid : ReferenceGrid, optional
        The trajectory's reference on this controller's sample grid (t_s, offset 0), e.g. the
        :attr:`~tiltrotor_drake.systems.reference.ReferenceSource.grid` of the reference source:
        at t = k·t_s the horizon reference is read from its rows k…k+N instead of evaluating
        the trajectory; other times evaluate it. Its trajectory and equilibrium are used when
        ``trajectory`` / ``equilibrium`` are not given (they must be the grid's when given).
    reference : str, optional
        The reference the horizon is sampled along off the grid: ``dissertation`` ((2.60), the
        default) or ``full_state``; default: the grid's when ``reference_grid`` is given.
    params : TiltrotorParams, optional
        The nominal parameters of the ``full_state`` horizon (default: the grid's, else Table 1's).
    """

    #: Run the common sample (hard QP accepted) as one numba call (control.fast_mpc) when the MPC's hard QP
    #: is fused with DAQP's C entry; False: always the Python path (the kernel's reference; same numbers).
    use_sample_kernel: bool = True

    def __init__(
        self,
        mpc: IncrementalMpc | NonIncrementalMpc,
        initial_input: NDArray[np.float64] | None = None,
        trajectory: Trajectory | None = None,
        equilibrium: Equilibrium | None = None,
        governor: heading.ReferenceGovernor | None = None,
        reference_grid: ReferenceGrid | None = None,
        reference: str | None = None,
        params: TiltrotorParams | None = None,
    ) -> None:
        super().__init__()
        if not isinstance(mpc, IncrementalMpc | NonIncrementalMpc):
            raise ValueError(f"mpc must be an IncrementalMpc or NonIncrementalMpc, got {type(mpc).__name__}")
        #: The per-sample math: heading frame, governor, MPC, memory (control.sampled).
        self.sampled = SampledMpc(mpc, governor, use_kernel=self.use_sample_kernel)
        self.governor = self.sampled.governor
        self.mpc = mpc
        self._incremental = mpc.design.kind is ControllerKind.I_SSMPC
        self._ts = mpc.settings.sample_time
        self._N, self._M = mpc.N, mpc.M
        u0 = np.zeros(N_INPUT) if initial_input is None else np.asarray(initial_input, dtype=float)
        if u0.shape != (N_INPUT,) or not np.all(np.isfinite(u0)):
            raise ValueError(f"initial_input must be {N_INPUT} finite numbers, got {initial_input!r}")
        if reference_grid is not None:
            if reference_grid.sample_time != self._ts:
                raise ValueError(f"reference_grid.sample_time ({reference_grid.sample_time:g} s) must be the MPC's "
                                 f"sample time ({self._ts:g} s)")
            if trajectory is not None and trajectory is not reference_grid.trajectory:
                raise ValueError("trajectory must be the reference_grid's trajectory (or omitted)")
            if equilibrium is not None and equilibrium != reference_grid.equilibrium:
                raise ValueError("equilibrium must be the reference_grid's equilibrium (or omitted)")
            trajectory, equilibrium = reference_grid.trajectory, reference_grid.equilibrium
        self._grid = reference_grid
        self._trajectory = trajectory
        if reference_grid is not None:
            reference = reference if reference is not None else reference_grid.reference
            params = params if params is not None else reference_grid.params
        self._reference = validate_reference_kind(reference if reference is not None else "dissertation")
        self._params = params if params is not None else TiltrotorParams()
        if trajectory is not None and equilibrium is None:
            equilibrium = hover_equilibrium(self._params)
        self._equilibrium = equilibrium
        # Reference over the horizon: samples k…k+N of the last call.
        self._horizon_states = np.zeros((mpc.N + 1, N_PHYSICAL))
        self._horizon_accs = np.zeros((mpc.N + 1, 3))
        self._horizon_k = -2
        self.set_name("i_ssmpc" if self._incremental else "ni_ssmpc")
        self._state_port = self.DeclareVectorInputPort(name="state", size=N_PHYSICAL)
        self._reference_port = self.DeclareVectorInputPort(name="reference", size=REFERENCE_SIZE)
        self._u_index = self.DeclareDiscreteState(BasicVector(u0))
        self._layout = self.sampled.layout  # the memory vector (control.memory.MemoryLayout)
        self._memory_index = self.DeclareDiscreteState(self._layout.size)
        self._log_index = self.DeclareDiscreteState(len(LOG_FIELDS))
        self._prediction_index = self.DeclareDiscreteState(3 * self._N)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=self._ts, offset_sec=0.0, update=self._update)
        self._control_port = self.DeclareStateOutputPort("control", self._u_index)
        self._log_port = self.DeclareStateOutputPort("mpc_log", self._log_index)
        self._prediction_port = self.DeclareStateOutputPort("mpc_prediction", self._prediction_index)

    # ---------------------------------------------------------------- ports
    def get_state_input_port(self):
        """The ``state`` input (20)."""
        return self._state_port

    def get_reference_input_port(self):
        """The ``reference`` input (27)."""
        return self._reference_port

    def get_control_output_port(self):
        """The ``control`` output (4)."""
        return self._control_port

    def get_log_output_port(self):
        """The ``mpc_log`` output (len(LOG_FIELDS))."""
        return self._log_port

    def get_prediction_output_port(self):
        """The ``mpc_prediction`` output (3·N predicted positions [m])."""
        return self._prediction_port

    # ---------------------------------------------------------------- memory helpers
    def integral_state(self, context: Context) -> NDArray[np.float64]:
        """ξ(k): the integral states [m·s, m·s, m·s, rad·s] held in ``context``."""
        return context.get_discrete_state(self._memory_index).get_value()[self._layout.integral].copy()

    def previous_input_error(self, context: Context) -> NDArray[np.float64]:
        """ũ(k−1) held in ``context`` [N, N·m]."""
        return context.get_discrete_state(self._memory_index).get_value()[self._layout.u_error].copy()

    def _horizon_reference(self, t: float, x_r: NDArray[np.float64], a_r: NDArray[np.float64]):
        if self._trajectory is None:
            return extrapolate_reference(x_r, a_r, self._ts, self._N), a_r
        k = self._grid.index(t) if self._grid is not None else None
        if k is not None:  # rows k…k+N of the shared grid: x_r(k+1…k+N), a_r(k…k+N−1)
            return self._grid.horizon(k, self._N)
        # x_r(k+i), a_r(k+i) are functions of the sample index alone when t is on the sample grid:
        # consecutive samples share N of their N + 1 trajectory evaluations, so the window of
        # samples k…k+N is shifted by one and only sample k+N is evaluated.
        ts, N = self._ts, self._N
        k = round(t / ts)
        on_grid = abs(t - k * ts) <= 1e-9 * max(1.0, abs(t))
        states, accs = self._horizon_states, self._horizon_accs
        if on_grid and k == self._horizon_k + 1:
            states[:-1] = states[1:]
            accs[:-1] = accs[1:]
            fresh = (N,)
        elif on_grid and k == self._horizon_k:
            fresh = ()
        else:
            fresh = range(N + 1)
        fresh = list(fresh)
        if self._reference == "full_state" and fresh:
            times = t + np.asarray(fresh, dtype=float) * ts
            rows = full_state_reference(self._trajectory, times, self._params, self._equilibrium)
            states[fresh] = rows[:, :N_PHYSICAL]
            accs[fresh] = evaluate_many(self._trajectory, times).acceleration
        for i in fresh if self._reference == "dissertation" else ():
            sample = self._trajectory.evaluate(t + i * ts)
            states[i] = reference_state(sample, self._equilibrium)
            accs[i] = sample.acceleration
        self._horizon_k = k if on_grid else -2
        return states[1:].copy(), accs[:-1].copy()

    # ---------------------------------------------------------------- the sample
    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        # Drake hands the update its discrete state preloaded with the context's (LeafSystem's dispatch must):
        # the memory is read there, one pybind call. On the grid the sample reads the horizon reference from
        # the grid's rows k…k+N itself.
        x = self._state_port.Eval(context)
        ref = self._reference_port.Eval(context)
        t = context.get_time()
        memory = discrete_state.get_mutable_value(self._memory_index)
        grid = self._grid
        k = grid.index(t) if grid is not None else None
        if k is not None:
            out = self.sampled.sample_on_grid(x, ref, memory, grid.rows(k, self._N + 1))
        else:
            states, acc = self._horizon_reference(t, ref[REFERENCE_STATE], ref[REFERENCE_ACCELERATION])
            out = self.sampled.sample(x, ref, memory, states, acc)
        discrete_state.set_value(self._u_index, out.u)  # one pybind call per group
        discrete_state.set_value(self._memory_index, out.memory)
        discrete_state.set_value(self._log_index, out.log)
        discrete_state.set_value(self._prediction_index, out.positions)
