"""The MPC's QP of one sample, declared as data: the constraint blocks and their compiled rows.

A sample's QP (3.16, 4.17, 4.36) is the cost J = Σ x̂ᵀΣ_ρx̂ + x̂(k+N)ᵀLx̂(k+N) + Σ vᵀΣ_λv over the
decision vector z = [v(k); …; v(k+M−1)] (v = Δũ for I-SSMPC, ũ for NI-SSMPC) and a list of
constraint blocks. A block says what it bounds and how:

- :class:`InputConstraint` — the inputs u = u_r + ũ at every move of the control horizon (4.18,
  4.19), or with ``increment=True`` the moves Δũ(k+j) = ũ(k+j) − ũ(k+j−1);
- :class:`StateConstraint` — predicted states through a selector matrix S (p × 24, on the error
  state x̃ = [x_s − x_r; ξ]) at the samples k+1…k+N (and the constraint-horizon tail): bounds on
  S·(x_r + x̃) that move with the reference (4.20), or on S·x̃ itself; its selector is written in
  the controller's heading frame or, with ``world_frame=True``, in the world frame (the builder
  rotates its (x, y), (ẋ, ẏ) and (ξ_x, ξ_y) columns by the reference heading every sample);
  ``soft`` with its ``penalty`` says how the soft QP of the fallback ladder relaxes it, and
  ``relax_to_fallback`` whether its rows are widened to the fallback LQR's plan
  (:class:`~tiltrotor_drake.control.mpc.BoxRelaxation`).

:func:`table3_constraints` declares Table 3 (Section 4.3.4) this way: the :class:`Arena` as a
world-frame position block, the :class:`StateBox` as a heading-frame block, and the integral
states as a block of their own when they are QP rows. :func:`compile_formulation` turns the
blocks into the arrays that the one QP builder (:mod:`.fast_qp`) reads; adding a kind of
constraint is one more block in a list, not a change of the builder.

Example: a bound |ż| ≤ 1 m/s on the vertical speed, on top of Table 3::

    vz = StateConstraint("vertical_speed", selector=unit_rows([12]), lower=[-1.0], upper=[1.0])
    settings = NonIncrementalMpcSettings(constraints=(vz,))
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tiltrotor_drake.control.constraints import Arena, StateBox

#: Size of the error state x̃ (20 physical error states, 4 integral states) and of the input.
N_ERROR: int = 24
N_INPUT: int = 4
N_PHYSICAL: int = 20
#: Column pairs of x̃ that rotate with the heading: (x, y), (ẋ, ẏ), (ξ_x, ξ_y).
ROTATING_PAIRS: tuple[tuple[int, int], ...] = ((0, 1), (10, 11), (20, 21))


def _vector(name: str, value: ArrayLike, n: int) -> NDArray[np.float64]:
    arr = np.array(value, dtype=float).reshape(-1)
    if arr.shape != (n,) or np.any(np.isnan(arr)):
        raise ValueError(f"{name} must have {n} numbers (±inf allowed, no NaN), got {value!r}")
    arr.setflags(write=False)
    return arr


def unit_rows(columns: ArrayLike, n: int = N_ERROR) -> NDArray[np.float64]:
    """The selector that picks ``columns`` of x̃ (one row each, in that order)."""
    columns = np.asarray(columns, dtype=int).reshape(-1)
    S = np.zeros((columns.size, n))
    S[np.arange(columns.size), columns] = 1.0
    return S


@dataclass(frozen=True)
class InputConstraint:
    """lower ≤ u(k+j) ≤ upper at every move j of the control horizon (4.18) [N, N, N·m, N·m];
    with ``increment=True``, lower ≤ Δũ(k+j) = ũ(k+j) − ũ(k+j−1) ≤ upper instead (Δũ(k) against
    the ũ(k−1) that the sampled controller keeps, for either MPC).

    Input constraints are hard on every level of the fallback ladder (the saturation applies the
    same box): the soft QP keeps them as they are, and the last levels clip to the input box.
    """

    name: str
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    increment: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "lower", _vector(f"{self.name}.lower", self.lower, N_INPUT))
        object.__setattr__(self, "upper", _vector(f"{self.name}.upper", self.upper, N_INPUT))
        _ordered(self.name, self.lower, self.upper)
        if not isinstance(self.increment, bool):
            raise ValueError(f"{self.name}.increment must be a bool, got {self.increment!r}")


@dataclass(frozen=True)
class StateConstraint:
    """lower ≤ S·(x_r(k+i) + x̃(k+i)) ≤ upper on the predicted samples i = 1…N (4.20).

    Attributes
    ----------
    name : a name for errors and logs.
    selector : (p, 24) S on x̃ = [x_s − x_r (20, order of (2.53)); ξ (4)].
    lower, upper : (p,) bounds in the rows' units; ±inf leaves a side open.
    absolute : True: the bound is on S·(x_r + x̃), the state itself, and moves with the reference
        (the reference has no integral part: on ξ the two readings agree); False: on S·x̃, the error.
    world_frame : the selector's (x, y), (ẋ, ẏ), (ξ_x, ξ_y) columns are world-frame; the builder
        rotates them into the heading frame the controller predicts in (the x, y arena).
    soft : relaxed by a slack in the soft QP of the fallback ladder (else kept hard there too).
    penalty : ℓ₁ weight of its slacks per unit of normalized violation (None: the settings'
        ``soft_penalty``); an exact penalty must exceed the rows' multipliers.
    relax_to_fallback : rows the fallback LQR's plan violates are widened to that plan's
        prediction when the settings ask for it (:class:`~tiltrotor_drake.control.mpc.BoxRelaxation`):
        Table 3's blocks are, so that a row the horizon cannot bring back asks no more than the
        fallback achieves; a block of your own is a bound the plan must meet (default False).
    """

    name: str
    selector: NDArray[np.float64]
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    absolute: bool = True
    world_frame: bool = False
    soft: bool = True
    penalty: float | None = None
    relax_to_fallback: bool = False

    def __post_init__(self) -> None:
        S = np.array(self.selector, dtype=float)
        if S.ndim != 2 or S.shape[1] != N_ERROR or S.shape[0] == 0 or not np.all(np.isfinite(S)):
            raise ValueError(f"{self.name}.selector must be a finite (p, {N_ERROR}) matrix with p ≥ 1, "
                             f"got shape {S.shape}")
        S.setflags(write=False)
        object.__setattr__(self, "selector", S)
        p = S.shape[0]
        object.__setattr__(self, "lower", _vector(f"{self.name}.lower", self.lower, p))
        object.__setattr__(self, "upper", _vector(f"{self.name}.upper", self.upper, p))
        _ordered(self.name, self.lower, self.upper)
        for flag in ("absolute", "world_frame", "soft", "relax_to_fallback"):
            if not isinstance(getattr(self, flag), bool):
                raise ValueError(f"{self.name}.{flag} must be a bool, got {getattr(self, flag)!r}")
        if self.penalty is not None and (isinstance(self.penalty, bool) or not isinstance(self.penalty, int | float)
                                         or not math.isfinite(self.penalty) or self.penalty <= 0):
            raise ValueError(f"{self.name}.penalty must be a positive finite number or None, got {self.penalty!r}")

    @property
    def num_rows(self) -> int:
        """p, the rows per predicted sample."""
        return self.selector.shape[0]


Constraint = InputConstraint | StateConstraint


def _ordered(name: str, lower: NDArray[np.float64], upper: NDArray[np.float64]) -> None:
    if np.any(lower > upper):
        bad = int(np.argmax(lower > upper))
        raise ValueError(f"{name}.lower[{bad}] = {lower[bad]} exceeds {name}.upper[{bad}] = {upper[bad]}")


def table3_constraints(arena: Arena, state_box: StateBox, integral_rows: bool) -> tuple[StateConstraint, ...]:
    """Table 3 (Section 4.3.4) as state blocks: the arena (world frame: x, y, z), the state box on
    φ, θ, ψ − ψ_r, α_r, α_l, γ₁, γ₂, the velocities and the angular rates (heading frame), and the
    integral states ξ when they are QP rows (``integral_rows``; else they are clamped or free)."""
    half = np.array(state_box.half_widths())
    blocks = [
        StateConstraint("arena", unit_rows([0, 1, 2]), arena.lower, arena.upper, world_frame=True,
                        relax_to_fallback=True),
        StateConstraint("state_box", unit_rows(range(3, N_PHYSICAL)), -half[:17], half[:17], relax_to_fallback=True),
    ]
    if integral_rows:
        blocks.append(StateConstraint("integral", unit_rows(range(N_PHYSICAL, N_ERROR)), -half[17:], half[17:],
                                      absolute=False, relax_to_fallback=True))
    return tuple(blocks)


# ----------------------------------------------------------------------------- compiled rows
@dataclass(frozen=True, eq=False)
class InputRows:
    """Compiled input blocks: simple bounds on z and general rows D·z, per entry e

        (lower_e − u_r(k+j_e)_{c_e}·[input]) − s_e·ũ(k−1)_{c_e}  ≤  (z or D·z)_e  ≤  (upper_e − …) − s_e·ũ(k−1)_{c_e}.

    Attributes
    ----------
    bound_columns : (b,) the z entry each simple bound acts on (several may act on one: intersected).
    bound_data, row_data : (b, 6) and (r, 6) per entry [lower, upper, j (the move whose u_r is
        subtracted, −1 for none), c (input component), s (coefficient of ũ(k−1)_c), 0].
    rows : (r, nz) D.
    clip_lower, clip_upper : (4,) the input box [N, N·m] that the last fallback levels clip to (±inf: none).
    """

    bound_columns: NDArray[np.int64]
    bound_data: NDArray[np.float64]
    rows: NDArray[np.float64]
    row_data: NDArray[np.float64]
    clip_lower: NDArray[np.float64]
    clip_upper: NDArray[np.float64]

    @property
    def has_bounds(self) -> bool:
        """Whether the QP has simple bounds on z."""
        return self.bound_columns.size > 0


@dataclass(frozen=True, eq=False)
class StateRows:
    """Compiled state blocks: p rows per predicted sample, as one CSR selector on x̃ (24 columns).

    Attributes
    ----------
    indptr, columns : CSR pattern of the stacked selectors (a world-frame row holds both columns of
        every rotating pair it touches).
    template : (p, 24) the stacked selectors, dense, as declared (world-frame rows in the world frame).
    lower, upper : (p,) bounds.
    flags : (p, 4) [absolute, world_frame, relax_to_fallback, soft] as 0/1.
    penalty : (p,) ℓ₁ weight of each row's slack (soft rows; NaN for hard rows).
    width : (p,) the normalization of each row's slack: half the width of its box (1 where infinite).
    blocks : the blocks, in row order, and their first rows (``starts``).
    """

    indptr: NDArray[np.int64]
    columns: NDArray[np.int64]
    template: NDArray[np.float64]
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    flags: NDArray[np.float64]
    penalty: NDArray[np.float64]
    width: NDArray[np.float64]
    blocks: tuple[StateConstraint, ...] = field(default=())
    starts: tuple[int, ...] = field(default=())

    @property
    def num_rows(self) -> int:
        """p, the state rows per predicted sample."""
        return self.lower.size

    def selector(self, heading: float = 0.0) -> NDArray[np.float64]:
        """(p, 24) the stacked selector in the heading frame of ψ_r = ``heading`` [rad]."""
        return rotate_selector(self.template, self.flags[:, 1] > 0, heading)


def rotate_selector(template: NDArray[np.float64], world: NDArray[np.bool_], heading: float) -> NDArray[np.float64]:
    """Selector rows on world-frame (x, y) pairs written in the frame of heading ψ: s_h = s_w·R_z(ψ)."""
    S = np.array(template, dtype=float)
    c, s = math.cos(heading), math.sin(heading)
    for a, b in ROTATING_PAIRS:
        wa, wb = template[world, a], template[world, b]
        S[world, a] = wa * c + wb * s
        S[world, b] = -wa * s + wb * c
    return S


def compile_input_rows(constraints: tuple[Constraint, ...], M: int, incremental: bool) -> InputRows:
    """The input blocks of ``constraints`` as simple bounds and rows on z (M moves of 4)."""
    nz = N_INPUT * M
    bounds: list[tuple[int, list[float]]] = []
    rows: list[tuple[NDArray[np.float64], list[float]]] = []
    clip_lo, clip_hi = np.full(N_INPUT, -np.inf), np.full(N_INPUT, np.inf)
    for block in constraints:
        if not isinstance(block, InputConstraint):
            continue
        if not block.increment:
            clip_lo, clip_hi = np.maximum(clip_lo, block.lower), np.minimum(clip_hi, block.upper)
        for j in range(M):
            for c in range(N_INPUT):
                coef, prev = _input_entry(block.increment, incremental, j, c, M)
                data = [block.lower[c], block.upper[c], -1.0 if block.increment else float(j), float(c), prev, 0.0]
                nonzero = np.flatnonzero(coef)
                if nonzero.size == 1 and coef[nonzero[0]] == 1.0:
                    bounds.append((int(nonzero[0]), data))
                else:
                    rows.append((coef, data))
    return InputRows(
        bound_columns=np.array([b[0] for b in bounds], dtype=np.int64),
        bound_data=np.array([b[1] for b in bounds], dtype=float).reshape(-1, 6),
        rows=np.array([r[0] for r in rows], dtype=float).reshape(-1, nz),
        row_data=np.array([r[1] for r in rows], dtype=float).reshape(-1, 6),
        clip_lower=clip_lo, clip_upper=clip_hi)


def _input_entry(increment: bool, incremental: bool, j: int, c: int, M: int) -> tuple[NDArray[np.float64], float]:
    """(coefficients on z, coefficient s of ũ(k−1)_c) of ũ(k+j)_c (or Δũ(k+j)_c) = coef·z + s·ũ(k−1)_c."""
    coef = np.zeros(N_INPUT * M)
    if incremental and increment:  # Δũ(k+j) = v(k+j)
        coef[j * N_INPUT + c] = 1.0
        return coef, 0.0
    if incremental:  # ũ(k+j) = ũ(k−1) + Σ_{l ≤ j} Δũ(k+l) (4.15)
        coef[c:(j + 1) * N_INPUT:N_INPUT] = 1.0
        return coef, 1.0
    coef[j * N_INPUT + c] = 1.0  # ũ(k+j) = v(k+j)
    if not increment:
        return coef, 0.0
    if j == 0:  # Δũ(k) = ũ(k) − ũ(k−1)
        return coef, -1.0
    coef[(j - 1) * N_INPUT + c] = -1.0  # Δũ(k+j) = ũ(k+j) − ũ(k+j−1)
    return coef, 0.0


def compile_state_rows(constraints: tuple[Constraint, ...], soft_penalty: float) -> StateRows:
    """The state blocks of ``constraints`` stacked into one CSR selector with per-row data."""
    blocks = tuple(b for b in constraints if isinstance(b, StateConstraint))
    if not blocks:
        empty = np.zeros(0)
        return StateRows(np.zeros(1, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros((0, N_ERROR)),
                         empty, empty, np.zeros((0, 4)), empty, empty)
    template = np.vstack([b.selector for b in blocks])
    lower = np.concatenate([b.lower for b in blocks])
    upper = np.concatenate([b.upper for b in blocks])
    flags = np.vstack([np.tile([float(b.absolute), float(b.world_frame), float(b.relax_to_fallback), float(b.soft)],
                               (b.num_rows, 1)) for b in blocks])
    penalty = np.concatenate([np.full(b.num_rows, (b.penalty if b.penalty is not None else soft_penalty)
                                      if b.soft else np.nan) for b in blocks])
    span = upper - lower
    width = np.where(np.isfinite(span), 0.5 * span, 1.0)
    width = np.where(width > 0, width, 1.0)
    pattern = template != 0
    for a, b in ROTATING_PAIRS:  # a world-frame row needs both columns of a pair it touches
        world = flags[:, 1] > 0
        touched = world & (pattern[:, a] | pattern[:, b])
        pattern[touched, a] = pattern[touched, b] = True
    indptr = np.concatenate([[0], np.cumsum(pattern.sum(axis=1))]).astype(np.int64)
    columns = np.nonzero(pattern)[1].astype(np.int64)
    starts = tuple(int(s) for s in np.cumsum([0] + [b.num_rows for b in blocks[:-1]]))
    return StateRows(indptr, columns, template, lower, upper, flags, penalty, width, blocks, starts)
