"""Independent checks of a terminal-cost design (L, K) against its vertex models."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from tiltrotor_drake.control.terminal_cost.problem import TerminalCostError, TerminalCostProblem


@dataclass
class Verification:
    """Checks of one design (L, K) against its vertex models.

    Attributes
    ----------
    L_eigenvalue_range : (min, max) eigenvalues of L.
    spectral_radii : spectral radius of A_i + B_i K per vertex (< 1 required).
    decrease_max_eigenvalues : max eigenvalue of (A_i+B_iK)ᵀL(A_i+B_iK) − L + Q + KᵀRK per vertex (< 0 required);
        −this is the vertex's margin.
    decrease_margin : −max over vertices of the above (> 0 means the decrease is strictly negative).
    relative_decrease_margin : decrease_margin / λ_max(L).
    """

    L_eigenvalue_range: tuple[float, float]
    spectral_radii: list[float]
    decrease_max_eigenvalues: list[float]
    decrease_margin: float
    relative_decrease_margin: float

    @property
    def vertex_count(self) -> int:
        return len(self.decrease_max_eigenvalues)

    @property
    def largest_decrease(self) -> float:
        """The largest decrease eigenvalue over the vertices (≤ 0 when the decrease condition holds)."""
        return max(self.decrease_max_eigenvalues)

    def margin_summary(self) -> dict[str, float]:
        """The vertices' margins −λ_max(decrease): smallest, median, largest."""
        m = -np.asarray(self.decrease_max_eigenvalues)
        return {"min": float(m.min()), "median": float(np.median(m)), "max": float(m.max())}

    @property
    def ok(self) -> bool:
        return (
            self.L_eigenvalue_range[0] > 0
            and max(self.spectral_radii) < 1.0
            and self.decrease_margin > 0.0
        )

    def as_dict(self) -> dict[str, Any]:
        return {
            "L_eigenvalue_range": list(self.L_eigenvalue_range),
            "spectral_radii": list(self.spectral_radii),
            "decrease_max_eigenvalues": list(self.decrease_max_eigenvalues),
            "decrease_margin": self.decrease_margin,
            "relative_decrease_margin": self.relative_decrease_margin,
            "ok": self.ok,
        }


def verify_terminal_cost(
    L: ArrayLike, K: ArrayLike, problem: TerminalCostProblem, raise_on_failure: bool = True
) -> Verification:
    """Check L ≻ 0, the Lyapunov decrease (3.45) at every vertex and Schur stability of A_i + B_i K.

    Raises :class:`TerminalCostError` naming the failed check unless ``raise_on_failure`` is False.
    """
    L = np.asarray(L, dtype=float)
    K = np.asarray(K, dtype=float)
    n, p = problem.num_states, problem.num_inputs
    if L.shape != (n, n) or K.shape != (p, n):
        raise TerminalCostError(f"design has L {L.shape}, K {K.shape}; expected ({n}, {n}) and ({p}, {n})")
    if not (np.all(np.isfinite(L)) and np.all(np.isfinite(K))):
        raise TerminalCostError("design contains non-finite entries")
    Ls = 0.5 * (L + L.T)
    eig = np.linalg.eigvalsh(Ls)
    stage = problem.Q + K.T @ problem.R @ K
    radii, decrease = [], []
    for A, B in problem.vertex_models():
        Acl = A + B @ K
        radii.append(float(np.max(np.abs(np.linalg.eigvals(Acl)))))
        D = Acl.T @ Ls @ Acl - Ls + stage
        decrease.append(float(np.linalg.eigvalsh(0.5 * (D + D.T)).max()))
    margin = -max(decrease)
    ver = Verification((float(eig[0]), float(eig[-1])), radii, decrease, margin, margin / float(eig[-1]))
    if raise_on_failure and not ver.ok:
        what = []
        if eig[0] <= 0:
            what.append(f"L is not positive definite (λ_min = {eig[0]:.3g})")
        if max(radii) >= 1:
            what.append(f"A_i + B K not Schur stable (max spectral radius {max(radii):.6f})")
        if margin <= 0:
            what.append(f"Lyapunov decrease not negative at every vertex (worst max eigenvalue {-margin:.3g})")
        raise TerminalCostError("terminal cost verification failed: " + "; ".join(what))
    return ver

