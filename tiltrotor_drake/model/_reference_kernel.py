"""The numba kernel of :class:`~tiltrotor_drake.model.reference_grid.ReferenceGrid`: u_r (2.61) for many rows.

A leaf module (numpy, numba and the generated model terms only) so that
:func:`tiltrotor_drake.model.kernel.float_kernel` can compile it with the model kernel.
"""

import numpy as np
from numba import njit

from tiltrotor_drake.model._generated_model_float import model_terms


@njit(cache=True)
def reference_inputs(rows, qdd, p, mu):
    """u_r (2.61) into ``rows[:, 20:24]`` from the x_r of ``rows[:, 0:20]`` and q̈_r ``qdd`` (n, 10).

    u_r = B(q_r)⁺·(M(q_r)·q̈_r + C(q_r, q̇_r)·q̇_r + μ·q̇_r + G(q_r)); B⁺ is computed again only
    when the reference angles change from one row to the next (B depends on them alone).
    """
    n = rows.shape[0]
    pinv = np.zeros((4, 10))
    angles = np.zeros(7)
    have = False
    for i in range(n):
        q = rows[i, 0:10].copy()
        qd = rows[i, 10:20].copy()
        M, Cqd, G, B = model_terms(q, qd, p)
        rhs = M @ qdd[i] + Cqd + mu * qd + G
        same = have
        if have:
            for j in range(7):
                if q[3 + j] != angles[j]:
                    same = False
                    break
        if not same:
            pinv = np.ascontiguousarray(np.linalg.pinv(B))
            angles[:] = q[3:10]
            have = True
        rows[i, 20:24] = pinv @ rhs
