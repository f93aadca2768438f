"""The acceleration box of a design from a trajectory's reference accelerations (Section 3.3).

The LMI (3.47) holds at the vertices of a box of reference accelerations (ẍ_r, ÿ_r, z̈_r)
(4.48), hence (by convexity) everywhere inside it: a design covers a trajectory whose
accelerations stay in its box. :func:`reference_box` is the symmetric box of sampled
accelerations with a margin, like the dissertation's ±0.5 m/s² polytope;
:func:`design_box` keeps the shipped design's box when it covers the box a trajectory needs,
so a slow trajectory flies the packaged design unchanged.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from tiltrotor_drake.control.linearization import DEFAULT_ACCELERATION_BOX, validate_acceleration_box

#: Margin on each side of the sampled peak: this fraction of the peak, and at least ``BOX_MINIMUM_MARGIN``.
BOX_RELATIVE_MARGIN = 0.1
#: The least margin on each side [m/s²] (also the half-width on an axis the trajectory does not accelerate on).
BOX_MINIMUM_MARGIN = 0.05
#: Half-widths are rounded up to a multiple of this [m/s²], so trajectories of nearly equal peaks share one design.
BOX_STEP = 0.05

Box = tuple[tuple[float, float], ...]


class TerminalCostBoxWarning(UserWarning):
    """The reference leaves the acceleration box the terminal cost is designed over (outside its guarantee)."""


def reference_box(accelerations: ArrayLike) -> Box:
    """The symmetric box ((−h, h) for ẍ_r, ÿ_r, z̈_r) [m/s²] that covers ``accelerations`` (n×3) with a margin.

    h = peak + max(``BOX_RELATIVE_MARGIN``·peak, ``BOX_MINIMUM_MARGIN``), rounded up to a multiple of
    ``BOX_STEP``, where peak is the largest |acceleration| on the axis.
    """
    a = np.asarray(accelerations, dtype=float).reshape(-1, 3)
    if a.shape[0] == 0 or not np.all(np.isfinite(a)):
        raise ValueError(f"accelerations must be finite n×3 samples (n ≥ 1), got shape {a.shape}")
    box = []
    for peak in np.abs(a).max(axis=0):
        half = float(peak) + max(BOX_RELATIVE_MARGIN * float(peak), BOX_MINIMUM_MARGIN)
        steps = math.ceil(half / BOX_STEP - 1e-9)  # a peak that lands on a step stays on it
        h = round(steps * BOX_STEP, 10)
        box.append((-h, h))
    return tuple(box)


def box_covers(outer: ArrayLike, inner: ArrayLike) -> bool:
    """Whether the box ``outer`` contains the box ``inner`` (both 3×2, [m/s²])."""
    o, i = validate_acceleration_box(outer), validate_acceleration_box(inner)
    return bool(np.all(o[:, 0] <= i[:, 0]) and np.all(i[:, 1] <= o[:, 1]))


def samples_outside(box: ArrayLike, accelerations: ArrayLike) -> list[tuple[str, float]]:
    """The axes on which ``accelerations`` (n×3) leave ``box``, each with the sample's acceleration that
    leaves it furthest [m/s²] (empty when the box covers every sample)."""
    b = validate_acceleration_box(box)
    a = np.asarray(accelerations, dtype=float).reshape(-1, 3)
    out = []
    for axis, (lo, hi), column in zip("xyz", b, a.T):
        if column.size and (column.min() < lo or column.max() > hi):
            worst = column.min() if lo - column.min() > column.max() - hi else column.max()
            out.append((axis, float(worst)))
    return out


def design_box(required: ArrayLike) -> Box:
    """The box to design for: the shipped design's (:data:`DEFAULT_ACCELERATION_BOX`) when it covers
    ``required``, else ``required``."""
    req = validate_acceleration_box(required)
    if box_covers(DEFAULT_ACCELERATION_BOX, req):
        return DEFAULT_ACCELERATION_BOX
    return tuple((float(lo), float(hi)) for lo, hi in req)
