"""The γ static floor: where any controller that holds x, y, z and ψ must settle under the Table 4 forces,
and the MSE that no settling controller removes."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from tiltrotor_drake.experiments.scenarios import chapter5_scenario
from tiltrotor_drake.model.equilibrium import EQUILIBRIUM_KEYS, hover_equilibrium
from tiltrotor_drake.model.params import COORDINATE_NAMES


def static_settled(steps: Sequence[Any], duration: float, params=None, yaw: float = 0.0) -> pd.DataFrame:
    """Where any controller holding x, y, z and ψ must settle under piecewise-constant steps.

    With x, y, z and ψ held and the vehicle at rest, the equations of motion reduce to
    B(q)·u + F_ext = G(q): ten equations in the ten unknowns (φ, θ, α_r, α_l, γ₁, γ₂, f_r,
    f_l, τ_r, τ_l) (:func:`~tiltrotor_drake.model.equilibrium.hover_equilibrium` with
    ``disturbance``). The settled load angles are therefore fixed by the statics and no
    settling controller can change them. ``steps``: objects with ``dof``, ``value`` [N,
    N·m], ``time`` [s] (switched on and kept, as Table 4). Returns one row per interval
    ``[start, end)`` of [0, duration] with the settled values and the reference (force-free)
    equilibrium in ``<key>_ref`` columns.
    """
    for i, s in enumerate(steps):
        if s.dof not in COORDINATE_NAMES:
            raise ValueError(f"steps[{i}].dof: unknown coordinate {s.dof!r}")
    if not (math.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be positive, got {duration}")
    reference = hover_equilibrium(params, yaw=yaw)
    times = sorted({0.0, *(float(s.time) for s in steps if 0.0 < s.time < duration)})
    rows = []
    for k, start in enumerate(times):
        F = np.zeros(len(COORDINATE_NAMES))
        for s in steps:
            if s.time <= start:
                F[COORDINATE_NAMES.index(s.dof)] += s.value
        eq = hover_equilibrium(params, yaw=yaw, disturbance=F) if np.any(F) else reference
        end = times[k + 1] if k + 1 < len(times) else duration
        rows.append({"start": start, "end": end, **eq.as_dict(),
                     **{f"{key}_ref": v for key, v in reference.as_dict().items()}})
    return pd.DataFrame(rows, columns=["start", "end", *EQUILIBRIUM_KEYS, *(f"{k}_ref" for k in EQUILIBRIUM_KEYS)])


def static_mse_floor(steps: Sequence[Any], duration: float, params=None, yaw: float = 0.0) -> dict[str, float]:
    """MSE [rad²] of φ, θ, α_r, α_l, γ₁, γ₂ about the hover equilibrium if every interval sat at its settled value.

    The time average of (q_settled − q*)² over [0, duration] (:func:`static_settled`):
    the part of Table 6's angle MSEs that no settling controller removes. Transients add
    to it (they can lower it only by overshooting towards the reference, briefly). Over
    the Table 4 steps and 100 s it is 0.0128 rad² for γ₁ and 0.0156 rad² for γ₂ on this
    model: the dissertation's MPCs (0.0130 / 0.0157) sit on it, its LQR (0.0080 / 0.0127)
    is below it.
    """
    frame = static_settled(steps, duration, params, yaw)
    w = (frame["end"] - frame["start"]).to_numpy() / duration
    return {c: float(np.sum(w * (frame[c] - frame[f"{c}_ref"]).to_numpy() ** 2))
            for c in ("phi", "theta", "alpha_r", "alpha_l", "gamma_1", "gamma_2")}


def protocol_floor(duration: float) -> dict[str, float]:
    """:func:`static_mse_floor` over the protocol's Table 4 steps and ``duration`` [s] (a plain task for a worker,
    which has the model kernel loaded; the main process then never loads it)."""
    return static_mse_floor(chapter5_scenario("lqr", 0.0, duration).disturbances.steps, duration)


def settled_curve(frame: pd.DataFrame, params=None) -> pd.DataFrame | None:
    """The static settled angles along a logged run (from its ``F_*`` columns), for plotting."""
    cols = [f"F_{c}" for c in COORDINATE_NAMES]
    if not set(cols) <= set(frame.columns) or len(frame) < 2:
        return None
    F = frame[cols].to_numpy()
    change = np.r_[0, 1 + np.flatnonzero(np.any(np.abs(np.diff(F, axis=0)) > 1e-12, axis=1))]
    t = frame["time"].to_numpy()
    rows = []
    for j, i in enumerate(change):
        eq = hover_equilibrium(params, yaw=float(frame["psi_ref"].iloc[i]) if "psi_ref" in frame else 0.0,
                               disturbance=F[i])
        end = t[change[j + 1]] if j + 1 < len(change) else t[-1]
        rows += [{"time": t[i], **eq.as_dict()}, {"time": end, **eq.as_dict()}]
    return pd.DataFrame(rows)
