"""I-SSMPC (Sections 3.1, 4.1) and NI-SSMPC (Sections 3.2, 4.2) on the error model.

Plain math, no Diagram: :class:`IncrementalMpc` and :class:`NonIncrementalMpc` turn the
error state at one sample into the error input, through a dense QP built by the one builder
(:mod:`tiltrotor_drake.control.fast_qp`) from the design and the constraint blocks
(:mod:`tiltrotor_drake.control.formulation`). The Drake wrapper is
:mod:`tiltrotor_drake.systems.mpc_controller`, which runs the MPC through
:class:`~tiltrotor_drake.control.sampled.SampledMpc`.

Error coordinates (Section 2.7): x̃ = [x_s − x_r; ∫C·(x_s − x_r)] (24 states, SI,
order of (2.53) then ∫x̃, ∫ỹ, ∫z̃ [m·s], ∫ψ̃ [rad·s]); ũ = u − u_r [N, N·m]. The tracking
target of the error model is the origin, so the cost is

    J = Σ_{i=1}^{N−1} x̂(k+i)ᵀ·Σ_ρ·x̂(k+i) + x̂(k+N)ᵀ·L·x̂(k+N) + Σ_{j=0}^{M−1} v(k+j)ᵀ·Σ_λ·v(k+j)

with v = Δũ and x̂ = [x̃; ũ(k−1)] (28 states) for I-SSMPC, v = ũ and x̂ = x̃ for NI-SSMPC:
(3.11)/(3.29) with W_y carrying L in its last block (4.12).

Constraints on every sample of the horizon: inputs u_min ≤ u_r(k+j) + ũ(k+j) ≤ u_max
(4.18), j = 0…M−1, and Table 3's states x_min ≤ x_r(k+i) + x̃(k+i) ≤ x_max (4.20), i = 1…N:
the arena (world frame), the state box (heading frame) and, as QP rows if asked, the integral
states; more blocks through ``MpcSettings.constraints``.

Modules: :mod:`.settings` (the settings and the choices they name), :mod:`.design` (model and
weights as arrays, the dissertation's design), :mod:`.step` (what a sample returns),
:mod:`.controller` (the two MPCs and the fallback ladder).
"""

from tiltrotor_drake.control.formulation import InputConstraint, StateConstraint, unit_rows
from tiltrotor_drake.control.kinds import ControllerKind
from tiltrotor_drake.control.mpc.controller import IncrementalMpc, Mpc, NonIncrementalMpc, make_mpc
from tiltrotor_drake.control.mpc.design import MpcDesign, TerminalWeight, affine_basis, build_design
from tiltrotor_drake.control.mpc.settings import (
    INPUT_LOWER,
    INPUT_UPPER,
    MPC_KINDS,
    N_ERROR,
    N_INPUT,
    N_PHYSICAL,
    STATE_LOWER,
    STATE_UPPER,
    BoxRelaxation,
    FallbackLevel,
    IncrementalMpcSettings,
    IntegralLimit,
    MpcSettings,
    NonIncrementalMpcSettings,
    PredictionModel,
)
from tiltrotor_drake.control.mpc.step import LOG_FIELDS, MpcStep, Plan

__all__ = [
    "ControllerKind", "MPC_KINDS", "N_PHYSICAL", "N_ERROR", "N_INPUT", "STATE_LOWER", "STATE_UPPER", "INPUT_LOWER",
    "INPUT_UPPER", "PredictionModel", "IntegralLimit", "BoxRelaxation", "FallbackLevel", "MpcSettings",
    "IncrementalMpcSettings", "NonIncrementalMpcSettings", "MpcDesign", "TerminalWeight", "affine_basis",
    "build_design", "Plan", "LOG_FIELDS", "MpcStep", "IncrementalMpc", "NonIncrementalMpc", "Mpc", "make_mpc",
    "InputConstraint", "StateConstraint", "unit_rows",
]
