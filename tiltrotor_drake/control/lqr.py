"""Infinite-horizon discrete LQR on the integral-augmented error model (Section 4.3, Appendix A.2).

The state is x̃_a = [x_s − x_sr; ∫(x − x_r); ∫(y − y_r); ∫(z − z_r); ∫(ψ − ψ_r)] (24, (2.64)),
the input ũ = u − u_r (4), the model the sampled (A_z, B_z) of (2.65) and the weights
Σ_ρ, Σ_λ of (4.43–4.45). The control law is ũ = −K x̃_a with
K = (R + B_zᵀ P B_z)⁻¹ B_zᵀ P A_z and P the stabilizing solution of the discrete Riccati equation.

``GainSchedule.HOVER`` uses the hover model (a = 0), as Appendix A.2;
``GainSchedule.REFERENCE_ACCELERATION`` re-solves the Riccati equation at the reference
acceleration of each step (memoized on a grid of ``schedule_resolution``).

``LqrGain.APPENDIX_A2`` replaces the Riccati design by the gain the dissertation printed
in Appendix A.2, (A.3) ("the gain matrix used in the LQR controller"), shipped as package
data ``data/appendix_a2_gain.csv``. How it is read (checked against the text; see ``docs/dissertation.md``):

* it is printed *transposed*, Keᵀ: 24 rows (the error states of (2.64) in the order
  q, q̇, ∫x, ∫y, ∫z, ∫ψ) by 4 columns (f_r, f_l, τ_r, τ_l);
* in milli-units, like the rest of Appendix A: mN (mN·m) per state unit, so the SI
  gain is K_A2 = (Keᵀ)ᵀ / 1000;
* it is applied as ũ = +K_A2·x̃_a (no minus sign): on the 24-state hover model
  (forward Euler, 12 ms) A_z + B_z·K_A2 has spectral radius 0.989, A_z − B_z·K_A2 1.997;
* it is *not* the Riccati gain of the printed weights (4.43–4.45): it is 4.6× larger
  (Frobenius) and couples x, θ, α errors into f_r and f_l with opposite signs; no reading
  of those weights (discrete or continuous, Euler or exact hold, A.1 or Chapter 2 model)
  rebuilds it to better than 57 %. It is therefore shipped as data, not recomputed.
"""

from __future__ import annotations

import enum
import functools
import importlib.resources
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from tiltrotor_drake.control.linearization import (
    NU,
    NX_AUGMENTED,
    SAMPLE_TIME,
    DiscreteErrorModel,
    Discretization,
    ModelKind,
    Weights,
    default_weights,
)
from tiltrotor_drake.model.params import TiltrotorParams


class GainSchedule(enum.Enum):
    """Which linear model the LQR gain is computed from."""

    HOVER = "hover"  #: one gain from the hover model (a = 0), as Appendix A.2
    REFERENCE_ACCELERATION = "reference_acceleration"  #: re-solved at the reference acceleration


class LqrGain(enum.Enum):
    """Where the LQR gain comes from."""

    RICCATI = "riccati"  #: the discrete Riccati solution for the weights (4.43–4.45) (default)
    APPENDIX_A2 = "appendix_a2"  #: the gain printed in the dissertation's Appendix A.2 (hover only)


#: Package file (under ``tiltrotor_drake/data``) holding Appendix A.2's Keᵀ as printed
#: (mN, mN·m per state unit), its source and sign convention in the header.
APPENDIX_A2_FILE: str = "appendix_a2_gain.csv"


@functools.cache
def _appendix_a2_printed() -> NDArray[np.float64]:
    text = importlib.resources.files("tiltrotor_drake").joinpath("data", APPENDIX_A2_FILE).read_text()
    rows = [line.split(",") for line in text.splitlines() if line.strip() and not line.startswith("#")]
    header, body = rows[0], rows[1:]
    if header != ["state", "f_r", "f_l", "tau_r", "tau_l"] or len(body) != NX_AUGMENTED:
        raise RuntimeError(f"{APPENDIX_A2_FILE}: expected the header state,f_r,f_l,tau_r,tau_l and {NX_AUGMENTED} rows")
    printed = np.array([[float(v) for v in row[1:]] for row in body])
    printed.flags.writeable = False
    return printed


def appendix_a2_gain() -> NDArray[np.float64]:
    """K_A2 (4×24) [N or N·m per state unit]: Appendix A.2's gain in SI, applied as ũ = +K_A2·x̃_a (plus sign).

    K_A2 = (Keᵀ)ᵀ / 1000 with Keᵀ the 24×4 matrix printed in (A.3) in mN (mN·m) per state
    unit; the columns are the 24 error states of (2.64). See the module docstring for the
    reading and why it is stable only with the + sign.
    """
    return _appendix_a2_printed().T / 1000.0


@dataclass(frozen=True)
class LqrSettings:
    """Settings of :class:`LqrController`.

    Attributes
    ----------
    sample_time : t_s [s].
    discretization : forward Euler (2.65) or exact zero-order hold.
    schedule : :class:`GainSchedule`.
    schedule_resolution : grid of the memoized scheduled gains [m/s²] (> 0).
    yaw : constant reference yaw of the linearization [rad].
    gain : :class:`LqrGain`; ``APPENDIX_A2`` requires the hover schedule and t_s = 12 ms
        (the gain was designed for them).
    """

    sample_time: float = SAMPLE_TIME
    discretization: Discretization = Discretization.FORWARD_EULER
    schedule: GainSchedule = GainSchedule.HOVER
    schedule_resolution: float = 0.01
    yaw: float = 0.0
    gain: LqrGain = LqrGain.RICCATI

    def __post_init__(self) -> None:
        if not (math.isfinite(self.sample_time) and self.sample_time > 0):
            raise ValueError(f"LqrSettings.sample_time must be positive, got {self.sample_time}")
        if not isinstance(self.discretization, Discretization):
            raise ValueError(f"LqrSettings.discretization must be a Discretization, got {self.discretization!r}")
        if not isinstance(self.schedule, GainSchedule):
            raise ValueError(f"LqrSettings.schedule must be a GainSchedule, got {self.schedule!r}")
        if not (math.isfinite(self.schedule_resolution) and self.schedule_resolution > 0):
            raise ValueError(f"LqrSettings.schedule_resolution must be positive, got {self.schedule_resolution}")
        if not math.isfinite(self.yaw):
            raise ValueError(f"LqrSettings.yaw must be finite, got {self.yaw}")
        if not isinstance(self.gain, LqrGain):
            raise ValueError(f"LqrSettings.gain must be an LqrGain, got {self.gain!r}")
        if self.gain is LqrGain.APPENDIX_A2:
            if self.schedule is not GainSchedule.HOVER:
                raise ValueError("LqrSettings.schedule: the Appendix A.2 gain is one hover gain; it cannot be scheduled")
            if abs(self.sample_time - SAMPLE_TIME) > 1e-12:
                raise ValueError(f"LqrSettings.sample_time: the Appendix A.2 gain is for t_s = {SAMPLE_TIME} s, "
                                 f"got {self.sample_time}")


class LqrDesignError(RuntimeError):
    """The discrete Riccati equation has no stabilizing solution for this model and these weights."""


def discrete_lqr(
    A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(K, P) of the infinite-horizon discrete LQR: u = −K x, P the stabilizing Riccati solution.

    Raises ``ValueError`` for inconsistent sizes and :class:`LqrDesignError` (a ``RuntimeError``)
    if no stabilizing solution exists.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    Q = np.asarray(Q, dtype=float)
    R = np.asarray(R, dtype=float)
    n, m = B.shape
    for name, M, shape in (("A", A, (n, n)), ("Q", Q, (n, n)), ("R", R, (m, m))):
        if M.shape != shape:
            raise ValueError(f"{name} must have shape {shape}, got {M.shape}")
    try:
        P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    except (ValueError, np.linalg.LinAlgError) as err:
        raise LqrDesignError(f"discrete Riccati equation has no stabilizing solution: {err}") from None
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    if np.max(np.abs(np.linalg.eigvals(A - B @ K))) >= 1.0:
        raise LqrDesignError("LQR gain does not stabilize the model")
    return K, P


class LqrController:
    """The LQR baseline as plain math: ``compute(x̃_a, a) -> ũ``.

    Parameters
    ----------
    params : plant parameters of the design model (default Table 1).
    weights : Σ_ρ (24), Σ_λ (4) (default (4.43–4.45)).
    settings : :class:`LqrSettings`.
    model : the sampled error model to design on (default: built from ``params`` and
        ``settings``; pass the scenario's :class:`~tiltrotor_drake.control.design.NominalDesign`
        ``error_model`` to reuse it).

    Attributes
    ----------
    K_hover : (4, 24) hover gain [N or N·m per state unit]; ũ = −K x̃_a (with
        ``LqrGain.APPENDIX_A2``: K_hover = −K_A2 of :func:`appendix_a2_gain`).
    P_hover : (24, 24) its Riccati solution (with ``APPENDIX_A2``: the cost-to-go of K_hover
        on the design model for the weights, from the discrete Lyapunov equation).
    """

    def __init__(
        self,
        params: TiltrotorParams | None = None,
        weights: Weights | None = None,
        settings: LqrSettings | None = None,
        model: DiscreteErrorModel | None = None,
    ) -> None:
        self.params = params if params is not None else TiltrotorParams()
        self.weights = weights if weights is not None else default_weights(self.params)
        self.settings = settings if settings is not None else LqrSettings()
        if not isinstance(self.weights, Weights):
            raise ValueError(f"weights must be a Weights, got {type(self.weights).__name__}")
        if not isinstance(self.settings, LqrSettings):
            raise ValueError(f"settings must be an LqrSettings, got {type(self.settings).__name__}")
        if model is not None:  # a model built once for the scenario (NominalDesign); it must match the settings
            if not isinstance(model, DiscreteErrorModel):
                raise ValueError(f"model must be a DiscreteErrorModel, got {type(model).__name__}")
            if (model.sample_time, model.method, model.affine.yaw) != (
                self.settings.sample_time, self.settings.discretization, self.settings.yaw
            ):
                raise ValueError("model does not match the settings (sample_time, discretization, yaw)")
            self.model = model
        else:
            self.model = DiscreteErrorModel.build(
                self.params, self.settings.sample_time, self.settings.discretization, yaw=self.settings.yaw
            )
        self._Q = self.weights.state_weight(ModelKind.NONINCREMENTAL)
        self._R = self.weights.input_weight()
        if self.settings.gain is LqrGain.APPENDIX_A2:
            A, B = self.model.model(np.zeros(3), ModelKind.NONINCREMENTAL)
            self.K_hover = -appendix_a2_gain()
            closed = A - B @ self.K_hover
            if np.max(np.abs(np.linalg.eigvals(closed))) >= 1.0:
                raise RuntimeError("the Appendix A.2 gain does not stabilize this design model")
            self.P_hover = scipy.linalg.solve_discrete_lyapunov(closed.T, self._Q + self.K_hover.T @ self._R @ self.K_hover)
        else:
            self.K_hover, self.P_hover = self._solve(np.zeros(3))
        self._memo: dict[tuple[int, int, int], NDArray[np.float64]] = {}

    def _solve(self, acceleration: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        A, B = self.model.model(acceleration, ModelKind.NONINCREMENTAL)
        return discrete_lqr(A, B, self._Q, self._R)

    def gain(self, acceleration: ArrayLike | None = None) -> NDArray[np.float64]:
        """K (4×24) for the reference acceleration (ẍ_r, ÿ_r, z̈_r) [m/s²] under the schedule."""
        if self.settings.schedule is GainSchedule.HOVER or acceleration is None:
            return self.K_hover
        a = np.asarray(acceleration, dtype=float)
        if a.shape != (3,) or not np.all(np.isfinite(a)):
            raise ValueError(f"acceleration must be 3 finite numbers, got {acceleration!r}")
        h = self.settings.schedule_resolution
        key = tuple(int(round(v / h)) for v in a)
        K = self._memo.get(key)
        if K is None:
            K = self._solve(np.array(key, dtype=float) * h)[0]
            self._memo[key] = K
        return K

    def compute(self, x_error_aug: ArrayLike, acceleration: ArrayLike | None = None) -> NDArray[np.float64]:
        """ũ = −K(a)·x̃_a [N, N, N·m, N·m] for the 24-state error x̃_a (units of (2.64))."""
        x = np.asarray(x_error_aug, dtype=float)
        if x.shape != (NX_AUGMENTED,):
            raise ValueError(f"x_error_aug must have {NX_AUGMENTED} entries, got shape {x.shape}")
        return -self.gain(acceleration) @ x

    @property
    def num_inputs(self) -> int:
        return NU
