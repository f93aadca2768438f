"""Terminal cost of Section 3.3: the discrete LMI (3.47) → L = M⁻¹, K = Y·M⁻¹.

For the vertices A_i (i = 1…8) of the acceleration box (4.48) and the common B of the
sampled error model (24 states, input ũ; or the 28-state incremental model, input Δu),

    min κ  s.t.  [κ x₀ᵀ; x₀ M] ⪰ 0,
                 [−M, (C_z M + D_z Y)ᵀ, (A_i M + B Y)ᵀ;
                  C_z M + D_z Y, −I, 0;
                  A_i M + B Y, 0, −M] ≼ −ε·I      (i = 1…8),

with z = [C_z x; D_z u], C_zᵀC_z = Q (Σ_ρ), D_zᵀD_z = R (Σ_λ), C_zᵀD_z = 0 (Q and R are
factored separately, so z stacks a state channel and an input channel).
The vertex LMI is the Schur complement of (A_i + B K)ᵀ L (A_i + B K) − L + Q + KᵀRK ≺ 0
(3.45), so L is a common Lyapunov matrix of every A_i + B K and an upper bound of the
infinite-horizon cost; the first LMI makes κ ≥ x₀ᵀ L x₀ (the objective (3.46)).
ε > 0 makes the decrease strictly negative (the top-left block also gives M ⪰ εI, so the
separate M ≻ 0 of (3.47) is implied).

A robust design (``TerminalCostSettings.uncertainty`` u > 0) imposes the vertex LMI on every
(A_i, B_i) of the acceleration vertices × the 2³ plants with the body and rotor masses, their
inertias and the load's mass and inertia scaled by 1 ± u independently (:func:`scaling_vertices`,
the factors of a scenario's ``uncertainty`` block): 64 vertices, each plant linearized along its
own reference, B_i per plant (the masses scale B). The model is not affine in the masses, so the
64 vertices are the check, not a proof for the plants between them. The verification reports the
decrease at each vertex; the cache key names u only when u > 0 (the nominal keys are unchanged).

The program is written in balanced coordinates (x = D x̂ with D from the Riccati solution
at one vertex, u = Σ_λ^(−1/2) û): without that the interior-point iterates stall (eig(L)
spans six decades). The objective can also be the weighted trace tr(diag(x₀)² L)
(:class:`TerminalObjective`), which, unlike x₀ᵀ L x₀, determines every direction of L.

The program is formulated in Drake's ``MathematicalProgram``
(:func:`formulate_terminal_cost_program`). Backends (:class:`SdpBackend`) read the program's
``LinearMatrixInequalityConstraint`` bindings:

* ``CVXOPT`` (default): cvxopt's ``conelp`` on the bindings' matrices with a KKT solver
  that forms the Schur complement from the Kronecker structure of the LMI (the matrix
  variables enter as sym(L·X·Rᵀ)): ≈ 3–5 s for either default design on 2 cores.
* ``CVXOPT_DENSE``: cvxopt's own dense KKT solver on the same data (≈ 20–40 s).
* ``DRAKE_CLARABEL``, ``DRAKE_SCS``, ``DRAKE_CSDP``: Drake's ``Solve`` (impractically slow or
  inaccurate at this size; kept for comparison on small problems).

cvxopt is GPL-3 and an optional extra (``pip install tiltrotor_drake[sdp]``); it is imported
only when needed. Designs are cached as ``.npz`` keyed by a hash of everything that defines
them; the package ships the default designs in ``tiltrotor_drake/data/terminal_cost/``.
Every returned design is verified (:func:`verify_terminal_cost`).

Modules, in the order they depend on each other:

* :mod:`.box`: :func:`reference_box` (the box of a trajectory's accelerations), :func:`design_box`;
* :mod:`.problem`: settings, enums, :class:`TerminalCostProblem`, :func:`build_problem`, the balancing scaling;
* :mod:`.formulation`: the structured LMI blocks and :func:`formulate_terminal_cost_program`;
* :mod:`.verification`: :class:`Verification`, :func:`verify_terminal_cost`;
* :mod:`.cvxopt_backend`: cvxopt's ``conelp`` with the structured KKT solver, :func:`single_threaded_blas`;
* :mod:`.solve`: :func:`solve_program` over every backend, :class:`TerminalCostResult`;
* :mod:`.cache`: :func:`design_key`, the cache directories, :func:`solve_terminal_cost`;
* :mod:`.cli`: :func:`cli_main` (``tiltrotor terminal-cost``).
"""

from tiltrotor_drake.control.terminal_cost.box import (
    BOX_MINIMUM_MARGIN,
    BOX_RELATIVE_MARGIN,
    BOX_STEP,
    TerminalCostBoxWarning,
    box_covers,
    design_box,
    reference_box,
    samples_outside,
)
from tiltrotor_drake.control.terminal_cost.cache import (
    CACHE_ENV,
    FORMULATION_VERSION,
    PACKAGE_DATA_DIR,
    cache_dir,
    cache_filename,
    design_key,
    solve_terminal_cost,
)
from tiltrotor_drake.control.terminal_cost.cache import (
    save_design as save_design,  # the benchmark fills a scratch cache
)
from tiltrotor_drake.control.terminal_cost.cli import cli_main
from tiltrotor_drake.control.terminal_cost.cvxopt_backend import (
    CVXOPT_TOLERANCES,
    NEAR_OPTIMAL_TOLERANCES,
    single_threaded_blas,
)
from tiltrotor_drake.control.terminal_cost.formulation import TerminalCostProgram, formulate_terminal_cost_program
from tiltrotor_drake.control.terminal_cost.problem import (
    InitialState,
    SdpBackend,
    TerminalCostError,
    TerminalCostProblem,
    TerminalCostSettings,
    TerminalObjective,
    build_problem,
    initial_state_vector,
    scaled_params,
    scaling_vertices,
)
from tiltrotor_drake.control.terminal_cost.solve import TerminalCostResult, solve_program
from tiltrotor_drake.control.terminal_cost.verification import Verification, verify_terminal_cost

__all__ = [
    "BOX_MINIMUM_MARGIN",
    "BOX_RELATIVE_MARGIN",
    "BOX_STEP",
    "CACHE_ENV",
    "CVXOPT_TOLERANCES",
    "FORMULATION_VERSION",
    "NEAR_OPTIMAL_TOLERANCES",
    "PACKAGE_DATA_DIR",
    "InitialState",
    "TerminalObjective",
    "SdpBackend",
    "TerminalCostBoxWarning",
    "TerminalCostError",
    "TerminalCostProblem",
    "TerminalCostProgram",
    "TerminalCostResult",
    "TerminalCostSettings",
    "Verification",
    "box_covers",
    "build_problem",
    "cache_dir",
    "cache_filename",
    "cli_main",
    "design_box",
    "design_key",
    "formulate_terminal_cost_program",
    "initial_state_vector",
    "single_threaded_blas",
    "reference_box",
    "samples_outside",
    "scaled_params",
    "scaling_vertices",
    "solve_program",
    "solve_terminal_cost",
    "verify_terminal_cost",
]
