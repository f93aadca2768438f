"""The model and weights of one MPC as arrays, and the dissertation's design of them."""

from __future__ import annotations

import dataclasses
import enum
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tiltrotor_drake.control.formulation import N_ERROR, N_INPUT
from tiltrotor_drake.control.kinds import ControllerKind
from tiltrotor_drake.control.linearization import DiscreteErrorModel, ModelKind, Weights, default_weights
from tiltrotor_drake.control.lqr import discrete_lqr
from tiltrotor_drake.control.terminal_cost import TerminalCostResult, TerminalCostSettings, solve_terminal_cost
from tiltrotor_drake.model.params import TiltrotorParams

__all__ = ["DEFAULT_ROBUST_UNCERTAINTY", "MpcDesign", "TerminalWeight", "affine_basis", "build_design"]

#: u of ``TerminalWeight.LMI_ROBUST`` when the settings name none: the ±30 % of Section 5.4.
DEFAULT_ROBUST_UNCERTAINTY = 0.3


def _array(name: str, value: ArrayLike, shape: tuple[int, ...]) -> NDArray[np.float64]:
    arr = np.array(value, dtype=float)
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    arr.setflags(write=False)
    return arr


def _symmetric_psd(name: str, value: ArrayLike, n: int, strict: bool) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=float)
    if arr.shape == (n,):
        arr = np.diag(arr)
    arr = np.array(_array(name, arr, (n, n)))
    if not np.allclose(arr, arr.T, rtol=1e-9, atol=1e-12):
        raise ValueError(f"{name} must be symmetric")
    arr = 0.5 * (arr + arr.T)
    lam = float(np.linalg.eigvalsh(arr).min())
    if (strict and lam <= 0) or lam < -1e-10 * max(1.0, float(np.abs(arr).max())):
        raise ValueError(f"{name} must be positive {'definite' if strict else 'semidefinite'} "
                         f"(smallest eigenvalue {lam:.3g})")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class MpcDesign:
    """Model and weights of one MPC, as arrays (from the error model, the LMI and the LQR designs).

    Attributes
    ----------
    kind : ControllerKind
        Which MPC the design is for; fixes n = 28 (incremental) or 24.
    A_basis : (4, n, n)
        Discrete A_z(a) = A_basis[0] + Σⱼ aⱼ·A_basis[1+j] for the reference
        acceleration a = (ẍ_r, ÿ_r, z̈_r) [m/s²] (forward Euler keeps A_z affine in a).
    B : (n, 4)
        Discrete B_z (or B̄_z) [state units per N or N·m].
    state_weight : (n, n)
        Stage weight Σ_ρ (or blkdiag(Σ_ρ, weight on ũ(k−1)) for I-SSMPC).
    input_weight : (4, 4)
        Σ_λ, on ũ (NI-SSMPC) or on Δũ (I-SSMPC).
    terminal_weight : (n, n)
        L, the last block of W_y (4.12).
    lqr_gain : (4, 24)
        K of the LQR fallback, ũ = −K·x̃ (24-state error).
    terminal_gain : (4, n) or None
        K_t of the terminal policy v = K_t·x̂ that L is designed for (the LMI's K = Y·M⁻¹);
        needed only with ``MpcSettings.constraint_horizon`` > 0.
    """

    kind: ControllerKind
    A_basis: NDArray[np.float64]
    B: NDArray[np.float64]
    state_weight: NDArray[np.float64]
    input_weight: NDArray[np.float64]
    terminal_weight: NDArray[np.float64]
    lqr_gain: NDArray[np.float64]
    terminal_gain: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.kind, ControllerKind) or not self.kind.is_mpc:
            raise ValueError(f"MpcDesign.kind must be ControllerKind.I_SSMPC or NI_SSMPC, got {self.kind!r}")
        n = self.num_states
        object.__setattr__(self, "A_basis", _array("MpcDesign.A_basis", self.A_basis, (4, n, n)))
        object.__setattr__(self, "B", _array("MpcDesign.B", self.B, (n, N_INPUT)))
        object.__setattr__(self, "state_weight",
                           _symmetric_psd("MpcDesign.state_weight", self.state_weight, n, False))
        object.__setattr__(self, "input_weight",
                           _symmetric_psd("MpcDesign.input_weight", self.input_weight, N_INPUT, True))
        object.__setattr__(self, "terminal_weight",
                           _symmetric_psd("MpcDesign.terminal_weight", self.terminal_weight, n, False))
        object.__setattr__(self, "lqr_gain", _array("MpcDesign.lqr_gain", self.lqr_gain, (N_INPUT, N_ERROR)))
        if self.terminal_gain is not None:
            object.__setattr__(self, "terminal_gain",
                               _array("MpcDesign.terminal_gain", self.terminal_gain, (N_INPUT, n)))

    @property
    def num_states(self) -> int:
        """n: 28 for I-SSMPC, 24 for NI-SSMPC."""
        return N_ERROR + N_INPUT if self.kind is ControllerKind.I_SSMPC else N_ERROR

    def A(self, acceleration: ArrayLike) -> NDArray[np.float64]:
        """A_z(a) for one acceleration (3,) → (n, n), or a sequence (N, 3) → (N, n, n)."""
        a = np.asarray(acceleration, dtype=float)
        n = self.num_states
        flat = self.A_basis.reshape(4, n * n)
        return (flat[0] + a @ flat[1:]).reshape(a.shape[:-1] + (n, n))

    def replace(self, **changes) -> MpcDesign:
        """A validated copy with ``changes`` (e.g. another ``terminal_weight``)."""
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        values.update(changes)
        return MpcDesign(**values)

    @classmethod
    def from_matrices(
        cls,
        kind: ControllerKind,
        A: ArrayLike,
        B: ArrayLike,
        state_weight: ArrayLike,
        input_weight: ArrayLike,
        terminal_weight: ArrayLike,
        lqr_gain: ArrayLike,
        terminal_gain: ArrayLike | None = None,
    ) -> MpcDesign:
        """A design whose A_z does not depend on the reference acceleration."""
        A = np.asarray(A, dtype=float)
        basis = np.zeros((4,) + A.shape)
        basis[0] = A
        return cls(kind, basis, B, state_weight, input_weight, terminal_weight, lqr_gain, terminal_gain)



class TerminalWeight(enum.Enum):
    """Where the terminal weight L of (4.12) comes from."""

    LMI = "lmi"  #: the terminal-cost LMI (3.47) over the acceleration polytope (the dissertation)
    #: (3.47) over the acceleration polytope × the masses and inertias scaled by 1 ± u (default u = 0.3)
    LMI_ROBUST = "lmi_robust"
    RICCATI = "riccati"  #: the discrete Riccati solution of the hover model (LQR cost-to-go)
    STAGE = "stage"  #: L = Σ_ρ (no terminal cost beyond the stage weight)


def affine_basis(model: DiscreteErrorModel, kind: ControllerKind) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(A_basis (4, n, n), B) of a :class:`~tiltrotor_drake.control.linearization.DiscreteErrorModel`.

    A_basis[0] = A_z(0), A_basis[1+j] = A_z(e_j) − A_z(0). Exact for forward Euler (A_z is
    then affine in a); for a zero-order hold this is the linearization of A_z in a.
    """
    mk = kind.model_kind
    A0, B = model.model(np.zeros(3), mk)
    basis = [A0] + [model.model(e, mk)[0] - A0 for e in np.eye(3)]
    return np.stack(basis), B


def build_design(
    kind: ControllerKind,
    params: TiltrotorParams | None = None,
    weights: Weights | None = None,
    terminal: TerminalWeight = TerminalWeight.LMI,
    model: DiscreteErrorModel | None = None,
    terminal_settings: TerminalCostSettings | None = None,
    terminal_cost: TerminalCostResult | None = None,
) -> MpcDesign:
    """The dissertation's design of one MPC from the plant parameters.

    Parameters
    ----------
    kind : ControllerKind
    params : TiltrotorParams (default Table 1).
    weights : linearization.Weights (default (4.43–4.45) at the hover equilibrium).
    terminal : TerminalWeight; ``LMI`` solves (or loads from the cache) the terminal-cost
        design of :mod:`tiltrotor_drake.control.terminal_cost` for the matching model kind;
        ``LMI_ROBUST`` the same design robust to the masses and inertias scaled by 1 ± u
        (``terminal_settings.uncertainty``, or :data:`DEFAULT_ROBUST_UNCERTAINTY` when that is 0).
    model : linearization.DiscreteErrorModel (default: built from ``params``, forward
        Euler at t_s = 12 ms).
    terminal_settings : terminal_cost.TerminalCostSettings (``LMI``, ``LMI_ROBUST`` only; its kind is set
        to match ``kind``).
    terminal_cost : terminal_cost.TerminalCostResult (``LMI``, ``LMI_ROBUST`` only): a design already solved or loaded
        (e.g. :meth:`~tiltrotor_drake.control.design.NominalDesign.terminal_cost`), used instead of
        solving for ``terminal_settings``; it must be the design of the matching model kind.

    The LQR fallback gain is the discrete LQR of the 24-state hover model with the same
    Σ_ρ, Σ_λ (the LQR baseline of Section 4.3). The terminal policy K_t is the LMI's K
    (``LMI``, ``LMI_ROBUST``) or the LQR gain of the controller's own model (``RICCATI``, ``STAGE``).
    """
    if not isinstance(kind, ControllerKind) or not kind.is_mpc:
        raise ValueError(f"kind must be ControllerKind.I_SSMPC or NI_SSMPC, got {kind!r}")
    if not isinstance(terminal, TerminalWeight):
        raise ValueError(f"terminal must be a TerminalWeight, got {terminal!r}")
    params = params if params is not None else TiltrotorParams()
    weights = weights if weights is not None else default_weights(params)
    model = model if model is not None else DiscreteErrorModel.build(params)
    mk = kind.model_kind
    basis, B = affine_basis(model, kind)
    Q, R = weights.state_weight(mk), weights.input_weight()
    A24, B24 = model.model(np.zeros(3), ModelKind.NONINCREMENTAL)
    K_lqr, _ = discrete_lqr(A24, B24, weights.state_weight(ModelKind.NONINCREMENTAL), R)
    K_model, S_model = discrete_lqr(basis[0], B, Q, R)
    K_t = -K_model  # terminal policy v = K_t·x̂ (the model's LQR unless the LMI supplies its own)
    if terminal is TerminalWeight.STAGE:
        L = Q
    elif terminal is TerminalWeight.RICCATI:
        L = S_model
    else:
        result = terminal_cost
        if result is None:
            ts = terminal_settings if terminal_settings is not None else TerminalCostSettings()
            ts = dataclasses.replace(ts, kind=mk, sample_time=model.sample_time, discretization=model.method)
            if terminal is TerminalWeight.LMI_ROBUST and ts.uncertainty == 0:
                ts = dataclasses.replace(ts, uncertainty=DEFAULT_ROBUST_UNCERTAINTY)
            result = solve_terminal_cost(params, weights, ts)
        L, K_t = result.L, result.K  # u = K·x (terminal_cost's convention)
    return MpcDesign(kind, basis, B, Q, R, L, K_lqr, K_t)
