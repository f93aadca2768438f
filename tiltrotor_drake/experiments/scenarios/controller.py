"""The ``controller`` block: the controller's kind and settings, its reference governor, its state box."""

from dataclasses import dataclass, field, fields

from tiltrotor_drake.control.constraints import StateBox
from tiltrotor_drake.control.kinds import ControllerKind
from tiltrotor_drake.control.linearization import INPUT_WEIGHT_GROUPS, STATE_WEIGHT_GROUPS
from tiltrotor_drake.control.qp import QpBackend
from tiltrotor_drake.experiments.schema import FINITE, POSITIVE, Rule, between, one_of, replaced, rules, vector

#: Range of ``controller.sample_time`` [s] in which every design exists: the LQR gain
#: stabilizes the model up to 2 s; the terminal-cost LMI (3.47) was solved at 1 ms, 50 ms,
#: 80 ms and 100 ms for both models and has no solution at 0.1 ms and 0.2 s.
SAMPLE_TIME_RANGE: tuple[float, float] = (1e-3, 0.1)
#: Largest prediction / constraint horizon [samples].
MAX_HORIZON = 100
#: ``controller.terminal_cost_box``: three [lower, upper] pairs of finite accelerations, lower < upper
#: (``min_length`` makes the schema check each pair's order, not only that its numbers are finite).
_ACCELERATION_BOX = vector(3, item=Rule(length=2, min_length=2, item=FINITE, interval=True))


@rules(position=Rule(low=0.0, low_open=True, allow_inf=True, note=".inf: no bound"),
       velocity=Rule(low=0.0, low_open=True, allow_inf=True, note=".inf: no bound"),
       heading=Rule(low=0.0, low_open=True, allow_inf=True, note=".inf: no bound"), rejoin_rate=POSITIVE)
@dataclass
class GovernorConfig:
    """The reference governor of every controller (``control.heading.ReferenceGovernor``).

    The error handed to the controller is bounded: position [m] and velocity [m/s] error
    norms, heading error [rad] (``.inf`` disables a bound); beyond them the controller is
    given a reference that re-joins the trajectory at ``rejoin_rate`` [rad/s]. The defaults
    lie above every error of the Chapter 5 runs (≤ 0.26 m, ≤ 0.45 m/s), which they do not change.
    """

    position: float = 0.3
    velocity: float = 0.5
    heading: float = 0.3
    rejoin_rate: float = 1.0


@rules(**{name: POSITIVE for name in (*STATE_WEIGHT_GROUPS, *INPUT_WEIGHT_GROUPS)})
@dataclass
class WeightFactors:
    """Factors multiplying the stage weights Σ_ρ, Σ_λ of (4.43–4.45), per group of states and inputs.

    Each factor multiplies the diagonal weights of its group (1: the dissertation's weight, > 1:
    that error costs more); every controller of the run uses the weights so scaled (the LQR gain,
    the MPC's stage cost, its terminal-cost LMI and its fallback LQR). States: ``position`` (x, y, z),
    ``attitude`` (φ, θ), ``heading`` (ψ), ``tilt`` (α_r, α_l), ``load`` (γ₁, γ₂), ``velocity``,
    ``angular_rate`` (φ̇, θ̇, ψ̇), ``tilt_rate``, ``load_rate``, ``integral_position`` (∫x̃, ∫ỹ, ∫z̃),
    ``integral_heading`` (∫ψ̃). Inputs: ``thrust`` (f_r, f_l), ``torque`` (τ_r, τ_l).
    (:meth:`~tiltrotor_drake.control.linearization.Weights.scaled`; ``tiltrotor tune`` searches them.)
    """

    position: float = 1.0
    attitude: float = 1.0
    heading: float = 1.0
    tilt: float = 1.0
    load: float = 1.0
    velocity: float = 1.0
    angular_rate: float = 1.0
    tilt_rate: float = 1.0
    load_rate: float = 1.0
    integral_position: float = 1.0
    integral_heading: float = 1.0
    thrust: float = 1.0
    torque: float = 1.0

    def factors(self) -> tuple[tuple[str, float], ...]:
        """The (group, factor) pairs whose factor is not 1, in field order (empty: the dissertation's weights)."""
        return tuple((f.name, float(getattr(self, f.name))) for f in fields(self) if getattr(self, f.name) != 1.0)


_TABLE_3 = StateBox()
_BOUND = Rule(low=0.0, low_open=True, allow_inf=True, note=".inf disables it")


@rules(angle=_BOUND, heading_error=_BOUND, velocity=_BOUND, angular_rate=_BOUND, integral=_BOUND)
@dataclass
class StateBoxConfig:
    """The symmetric state bounds of Table 3 (Section 4.3.4); ``.inf`` disables one.

    angle [rad]: |φ|, |θ|, |α_r|, |α_l|, |γ₁|, |γ₂| (±30°). heading_error [rad]: |ψ − ψ_r|
    (±30°). velocity [m/s]: |ẋ|, |ẏ|, |ż| in the frame of the reference heading.
    angular_rate [rad/s]: the seven angular rates. integral [m·s, rad·s]: the four integral
    states, enforced as ``controller.integral_limit`` says. The defaults are Table 3's.
    """

    angle: float = _TABLE_3.angle
    heading_error: float = _TABLE_3.heading_error
    velocity: float = _TABLE_3.velocity
    angular_rate: float = _TABLE_3.angular_rate
    integral: float = _TABLE_3.integral

    def box(self) -> StateBox:
        """These bounds as the control layer's :class:`~tiltrotor_drake.control.constraints.StateBox`."""
        return StateBox(self.angle, self.heading_error, self.velocity, self.angular_rate, self.integral)


@replaced(integral_bound="state_box.integral")
@rules(kind=one_of(ControllerKind), sample_time=between(*SAMPLE_TIME_RANGE, note="the range where the designs exist"),
       horizon=between(1, MAX_HORIZON), control_horizon=between(1, MAX_HORIZON), qp_solver=one_of(QpBackend),
       terminal_cost=one_of(("lmi", "lmi_robust", "riccati", "none")), integral_limit=one_of(("anti_windup", "qp_rows", "none")),
       box_relaxation=one_of(("fallback", "none")),
       constraint_horizon=between(0, MAX_HORIZON), gain=one_of(("riccati", "appendix_a2")),
       terminal_cost_box=_ACCELERATION_BOX, terminal_cost_reference=one_of(("dissertation", "full_state")))
@dataclass
class ControllerConfig:
    """Controller choice and settings.

    kind: ``lqr``, ``i_ssmpc`` or ``ni_ssmpc``. sample_time [s] (t_s = 12 ms).
    horizon N and control_horizon M (default 1 for I-SSMPC, 2 for NI-SSMPC).
    qp_solver: ``clarabel`` (default), ``osqp`` or ``daqp``. state_constraints: apply the
    Section 4.3.4 state box. time_varying_prediction: build A_z(k+j) from the future
    reference accelerations instead of freezing A_z(k). terminal_cost: ``lmi`` (3.47),
    ``lmi_robust`` ((3.47) at every plant with masses, inertias and load scaled by 1 ± 0.3),
    ``riccati`` (the LQR cost-to-go of the hover model) or ``none`` (L = Σ_ρ).
    terminal_cost_box: the reference accelerations [[ẍ lo, hi], [ÿ lo, hi], [z̈ lo, hi]] [m/s²] the
    LMI (3.47) is designed over (the polytope (4.48); ``[[-0.5, 0.5], [-0.5, 0.5], [-0.5, 0.5]]`` is the
    dissertation's). Default null: the box of the trajectory's accelerations sampled over the whole
    run, symmetric, with a margin of 10 % and at least 0.05 m/s² per side (rounded up to 0.05 m/s²);
    the shipped ±0.5 m/s² design when it covers that box. A given box that the trajectory leaves
    draws a warning.
    terminal_cost_reference: the reference the LMI's vertex models are linearized along:
    ``dissertation`` (default; (2.60), the polytope of Sec. 3.3, exact for any box) or
    ``full_state`` (the exact linearizations at the box's vertices along the full-state
    reference). The prediction model follows ``trajectory.reference`` either way. Measured on the
    12 s figure eight: ``full_state`` makes the LMI's L 6–14× the hover Riccati weight on y, φ,
    v_y, γ₁ and both MPCs track worse than the LQR, so it is not the default.
    state_box: the state bounds of Table 3 (:class:`StateBoxConfig`).
    integral_limit: how the ±``state_box.integral`` bound on the integral states (Section
    4.3.4) is enforced: ``none`` (not enforced, default), ``anti_windup`` (clamp the
    integrator) or ``qp_rows`` (bound ξ(k+i) in the QP, literally (4.20)). The clamp caps
    the integral action below what the −30 % plant under the Table 4 steps needs (x RMSE
    0.17 m against the LQR's 0.035 m, whose integrator is not clamped), so it is not the default.
    governor: the bound on the error handed to the controller (:class:`GovernorConfig`).
    weights: factors on the stage weights (4.43–4.45) per group of states and inputs
    (:class:`WeightFactors`; all 1 by default: the dissertation's weights).
    constraint_horizon: extra samples after N on which the state box is imposed
    through the terminal gain (0 = the dissertation). lqr_scheduled: re-schedule the
    LQR gain with the reference acceleration. gain (``lqr`` only): ``riccati`` (the
    Riccati design for the weights (4.43–4.45), default) or ``appendix_a2`` (the gain
    printed in the dissertation's Appendix A.2, see :mod:`tiltrotor_drake.control.lqr`).
    box_relaxation (MPCs): ``fallback`` (default) widens the state-box rows that the
    fallback LQR's plan violates to that plan (the MPC does no worse than its LQR on them;
    the horizon cannot steer them back), ``none`` is the literal box.
    """

    kind: str = "lqr"
    sample_time: float = 0.012
    horizon: int = 5
    control_horizon: int | None = None
    qp_solver: str = "clarabel"
    state_constraints: bool = True
    time_varying_prediction: bool = False
    terminal_cost: str = "lmi"
    terminal_cost_box: list[list[float]] | None = None
    terminal_cost_reference: str = "dissertation"
    integral_limit: str = "none"
    state_box: StateBoxConfig = field(default_factory=StateBoxConfig)
    constraint_horizon: int = 0
    lqr_scheduled: bool = False
    box_relaxation: str = "fallback"
    governor: GovernorConfig = field(default_factory=GovernorConfig)
    gain: str = "riccati"
    weights: WeightFactors = field(default_factory=WeightFactors)
