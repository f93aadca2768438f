"""The one QP builder of the MPCs: buffers allocated once, filled per sample by numba kernels.

:class:`FastQp` holds, for one controller, the constants (the affine model basis, the weights,
the compiled constraint blocks of :mod:`.formulation`) and every buffer the sample needs;
:meth:`FastQp.build` fills the hard QP of a sample in place (:func:`.qp_kernels.build`: no
allocation, only vectors and the a-dependent matrices change), :meth:`FastQp.step` (after
:meth:`FastQp.bind_daqp`) builds, relaxes, solves with DAQP's C entry and checks it in one call.
:func:`daqp_step` and :func:`fused_result` turn the step's output into the
:class:`~tiltrotor_drake.control.qp.QpResult` that ``build`` + ``DaqpQpSolver.solve_fast`` give.

With a fallback gain (``MpcSettings.box_relaxation = "fallback"``, the default), every build
then widens the state rows that the fallback LQR's plan violates to that plan
(:func:`.qp_step_kernels.relax`).
"""

from __future__ import annotations

import ctypes
import math
import time

import numpy as np
from numpy.typing import NDArray

from tiltrotor_drake.control import daqp_c, qp_kernels, qp_step_kernels
from tiltrotor_drake.control.formulation import N_ERROR, InputRows, StateRows
from tiltrotor_drake.control.qp import DAQP_STATUS, UNCONSTRAINED, QpBackend, QpData, QpResult, QpStatus
from tiltrotor_drake.control.qp_layout import (
    BUFFERS,
    CONSTANTS,
    HEADER,
    INTS,
    N_OPTS,
    N_OUT,
    O_ADDR,
    O_HAS_DAQP,
    O_INCREMENTAL,
    O_RELAX,
    O_TRY_UNCONSTRAINED,
    O_WARM,
    O_WARM_VALID,
    R_RELAXED,
)


def _shapes(n: int, N: int, M: int, nrows: int, nb: int, nA: int, nnz: int, ns: int) -> dict[str, tuple[int, ...]]:
    nz, m, Nn = 4 * M, 4, N * n
    return {
        "Av": (nA, nnz), "G": (N, n, m), "S": (N, n, m), "PT": (nz, Nn), "f": (Nn,), "H": (nz, nz), "g": (nz,),
        "C": (nrows, nz), "rlo": (nrows,), "rhi": (nrows,), "zlo": (nz,), "zhi": (nz,), "XT": (2, nz + 1, n),
        "Phi": (n, n), "LPT": (nz + 1, n), "tmp": (n, m), "x0": (n,), "We": (Nn,), "z": (nz,), "pred": (Nn,),
        "chol": (nz, nz), "bu": (nb + nrows,), "bl": (nb + nrows,), "r": (nb + nrows,), "zd": (nz,),
        "lam": (max(nb + nrows, 1),), "zf": (nz,), "out": (N_OUT,),
        "dres": (ctypes.sizeof(daqp_c.DaqpResult) // 8 + 1,), "sense": ((nb + nrows + 1) // 2 + 1,), "sv": (ns,),
        "rref": (nrows,),
    }


class FastQp:
    """Buffers, constants and kernels of one MPC's hard QP (see the module docstring).

    Parameters
    ----------
    design : the MpcDesign (A_basis, B, weights, K_t).
    N, M : prediction and control horizons.
    time_varying : A_z(k+j) per step instead of A_z(k).
    inputs, states : the compiled constraint blocks (:func:`~.formulation.compile_input_rows`,
        :func:`~.formulation.compile_state_rows`).
    T : constraint-horizon samples after N (state rows on the terminal policy's tail).
    Wu : (M·4, M·4) blkdiag(Σ_λ, …).
    fallback_gain : (4, 24) LQR gain K, or None: relax the state rows to the fallback's plan after each build.
    """

    def __init__(self, design, N: int, M: int, time_varying: bool, inputs: InputRows, states: StateRows, T: int,
                 Wu: NDArray[np.float64], fallback_gain: NDArray[np.float64] | None = None) -> None:
        n, m, nz = design.num_states, 4, 4 * M
        nx = N_ERROR
        p = states.num_rows
        T = T if p else 0
        W = np.array(design.state_weight, dtype=float)
        wdiag = bool(np.count_nonzero(W - np.diag(np.diag(W))) == 0)
        Kt = np.zeros((m, n)) if design.terminal_gain is None else np.array(design.terminal_gain, dtype=float)
        ni = inputs.rows.shape[0]
        nrows = ni + (N + T) * p
        nb = nz if inputs.has_bounds else 0
        nA = N if time_varying else 1
        pattern = np.any(design.A_basis != 0, axis=0)
        rows, cols = np.nonzero(pattern)
        indptr = np.concatenate([[0], np.cumsum(pattern.sum(axis=1))])
        shapes = _shapes(n, N, M, nrows, nb, nA, len(cols), states.columns.size)
        relax = fallback_gain is not None and p > 0
        consts = {
            "Abv": design.A_basis[:, rows, cols], "B": np.asarray(design.B, dtype=float),
            "wt": np.tile(np.diag(W), N - 1), "W": W, "L": np.asarray(design.terminal_weight, dtype=float),
            "Wu": np.asarray(Wu, dtype=float), "BK": np.asarray(design.B, dtype=float) @ Kt,
            "K": np.array(fallback_gain, dtype=float) if relax else np.zeros((m, nx)),
            "clip_lo": inputs.clip_lower, "clip_hi": inputs.clip_upper, "tol": np.zeros(2),
            "bound_data": inputs.bound_data, "row_data": inputs.row_data, "s_template": states.template,
            "s_lower": states.lower, "s_upper": states.upper, "s_flags": states.flags,
        }
        ints = {"a_indptr": indptr, "a_indices": cols, "bound_columns": inputs.bound_columns,
                "s_indptr": states.indptr, "s_columns": states.columns}
        header = {"N": n, "HN": N, "M": M, "NZ": nz, "NP": p, "T": T, "TV": int(time_varying), "WDIAG": int(wdiag),
                  "NNZ": len(cols), "NI": ni, "NROWS": nrows, "NA": nA, "NB": nb, "NX": nx,
                  "NBE": inputs.bound_columns.size}
        self._pack(header, shapes, consts, ints)
        v = self.views
        v["zlo"][:] = -np.inf
        v["zhi"][:] = np.inf
        v["C"][:ni] = inputs.rows
        self.n, self.N, self.M, self.nz, self.nb, self.nrows = n, N, M, nz, nb, nrows
        #: State rows per predicted sample, and the compiled blocks they come from.
        self.num_state_rows, self.state_rows, self.input_rows = p, states, inputs
        self.H, self.g, self.C, self.f = v["H"], v["g"], v["C"], v["f"]
        self.P = v["PT"].T  # (N·n, nz) view
        self.bu, self.bl, self.z, self.pred = v["bu"], v["bl"], v["z"], v["pred"]
        self.data = QpData(self.H, self.g, self.C, v["rlo"], v["rhi"], v["zlo"] if nb else None, v["zhi"] if nb else None)
        self._zero = np.zeros(4)
        self._incremental = n > nx
        #: Flags of the fused step (:meth:`step`), its warm-start state and DAQP's addresses (a view of ``ci``).
        self.opts = self.ci[self.ci[HEADER.index("OPTS")]:]
        self.opts[O_RELAX] = int(relax)
        self.opts[O_INCREMENTAL] = int(self._incremental)
        self.out = v["out"]
        #: DAQP's working-set flags of the last solve (int32, a view of the buffers).
        self.sense = v["sense"].view(np.int32)[:nb + nrows]
        self._tol = self.constant("tol")
        self._c: daqp_c.CDaqp | None = None
        #: State rows widened to the fallback's plan by the last build.
        self.relaxed_rows = 0
        #: Length of the ``result`` vector of :meth:`step`.
        self.result_size = 8 + nz + N * n

    def _pack(self, header: dict, shapes: dict, consts: dict, ints: dict) -> None:
        """``ci`` (header, segment offsets, integer segments, options), ``cf`` (constants) and ``wk`` (buffers)."""
        offsets: list[int] = []
        q = 0
        for name in BUFFERS:
            size = int(np.prod(shapes[name]))
            offsets += [q, q + size]
            q += size
        self.wk = np.zeros(q)
        p = 0
        for name in CONSTANTS:
            size = int(np.asarray(consts[name]).size)
            offsets += [p, p + size]
            p += size
        self.cf = np.concatenate([np.ravel(np.asarray(consts[name], dtype=float)) for name in CONSTANTS])
        first = len(HEADER) + len(offsets) + 2 * len(INTS)
        int_data: list[int] = []
        for name in INTS:
            values = [int(x) for x in np.asarray(ints[name]).reshape(-1)]
            offsets += [first + len(int_data), first + len(int_data) + len(values)]
            int_data += values
        head = [header[name] for name in HEADER[:-1]] + [first + len(int_data)]  # OPTS last
        self.ci = np.array(head + offsets + int_data + [0] * N_OPTS, dtype=np.int64)
        self._offsets = offsets
        self.views: dict[str, NDArray[np.float64]] = {}
        for k, name in enumerate(BUFFERS):
            a, b = offsets[2 * k], offsets[2 * k + 1]
            self.views[name] = self.wk[a:b].reshape(shapes[name])

    def constant(self, name: str) -> NDArray[np.float64]:
        """The constant ``name`` of :data:`~.qp_layout.CONSTANTS` (a flat view of ``cf``)."""
        k = len(BUFFERS) + CONSTANTS.index(name)
        return self.cf[self._offsets[2 * k]:self._offsets[2 * k + 1]]

    def build(self, x_error, u_prev, u_ref, x_ref, acceleration, heading: float = 0.0) -> float:
        """Fill the buffers for one sample; returns the constant c of J = ½zᵀHz + gᵀz + c.

        float arrays: x̃(k) (24), ũ(k−1) (4) or None, u_r (4) or (M, 4), x_r (20) or (N, 20),
        a_r (3) or (N, 3); a held (1-D) value applies to every sample of the horizon. ``heading``:
        ψ_r of the frame the errors are given in [rad].
        """
        # The references flat (ravel of C-contiguous arrays is a view): one compiled signature for every caller.
        u_prev = self._zero if u_prev is None else u_prev
        u_ref = u_ref if u_ref.ndim == 1 else u_ref.ravel()
        c = qp_kernels.build(self.ci, self.cf, self.wk, x_error, u_prev, u_ref, x_ref if x_ref.ndim == 1 else x_ref.ravel(),
                             acceleration if acceleration.ndim == 1 else acceleration.ravel(), float(heading))
        self.relaxed_rows = qp_step_kernels.relax(self.ci, self.cf, self.wk, x_error, u_prev, u_ref[0:4], self._incremental) \
            if self.opts[O_RELAX] else 0
        return c

    def bind_daqp(self, iteration_limit: int, try_unconstrained: bool, warm_start: bool, feasibility_tol: float,
                  active_tol: float) -> bool:
        """Let :meth:`step` call DAQP's C entry point on these buffers (:mod:`.daqp_c`); False if it cannot.

        The tolerances are the result check's (:class:`~tiltrotor_drake.control.qp.QpSolverSettings`).
        """
        self._tol[0], self._tol[1] = feasibility_tol, active_tol
        self.opts[O_TRY_UNCONSTRAINED] = int(try_unconstrained)
        self.opts[O_WARM] = int(warm_start)
        self.opts[O_WARM_VALID] = 0
        if not daqp_c.available():
            self.opts[O_HAS_DAQP] = 0
            return False
        v = self.views
        self._c = daqp_c.CDaqp(self.H, self.g, self.C, self.bu, self.bl, v["zd"], v["lam"][:self.nb + self.nrows],
                               self.sense, iteration_limit, result=v["dres"])
        self.opts[O_ADDR:O_ADDR + 4] = self._c.addresses
        self.opts[O_HAS_DAQP] = 1
        return True

    @property
    def daqp_bound(self) -> bool:
        """Whether :meth:`step` solves with DAQP's C entry (:meth:`bind_daqp` succeeded)."""
        return bool(self.opts[O_HAS_DAQP])

    def step(self, x_error, u_prev, u_ref, x_ref, acceleration, result: NDArray[np.float64],
             heading: float = 0.0) -> list[float]:
        """Build, relax and solve the hard QP in one numba call; returns ``out`` (the ``R_*`` entries) as floats.

        The shortcut (:meth:`solve_unconstrained`, when enabled) leaves z in :attr:`z`; DAQP
        (when bound, :meth:`bind_daqp`) leaves it in ``views["zd"]``; ``out[R_BY]`` says which
        (0, 1; 2: neither ran, the caller solves the QP in :attr:`data` itself). The predicted
        states P·z + f are in :attr:`pred`. When a solver ran, ``result`` (length
        :attr:`result_size`) receives [u_r(k) + ũ(k); ũ(k); z; P·z + f]. The iteration limit,
        warm start, shortcut and check tolerances are those given to :meth:`bind_daqp`.
        """
        u_prev = self._zero if u_prev is None else u_prev
        qp_step_kernels.qp_step(self.ci, self.cf, self.wk, x_error, u_prev, u_ref if u_ref.ndim == 1 else u_ref.ravel(),
                         x_ref if x_ref.ndim == 1 else x_ref.ravel(),
                         acceleration if acceleration.ndim == 1 else acceleration.ravel(), heading, result)
        values = self.out.tolist()
        self.relaxed_rows = int(values[R_RELAXED])
        return values

    def solve_unconstrained(self, feasibility_tol: float, active_tol: float) -> tuple[bool, float, int, float]:
        """(ok, objective, n_active, violation) of z* = −H⁻¹g (in :attr:`z`, predictions in :attr:`pred`)."""
        return qp_step_kernels.unconstrained(self.ci, self.wk, feasibility_tol, active_tol)

    def check(self, z, feasibility_tol: float, active_tol: float) -> tuple[float, int, bool]:
        """:func:`~tiltrotor_drake.control.qp.check_solution` of ``z`` (and :attr:`pred` = P·z + f)."""
        return qp_step_kernels.check(self.ci, self.wk, z, feasibility_tol, active_tol)


def daqp_step(fast: FastQp, x_error, u_prev, u_ref, x_ref, acceleration, heading: float = 0.0
              ) -> tuple[QpResult, float, NDArray[np.float64]]:
    """(checked hard-QP result, constant c, result vector) of one sample by :meth:`FastQp.step`, DAQP's C entry bound.

    The same result as :meth:`FastQp.build` followed by
    :meth:`~tiltrotor_drake.control.qp.DaqpQpSolver.solve_fast`, from one numba call with the
    iteration limit, warm start, shortcut and check tolerances given to :meth:`FastQp.bind_daqp`;
    ``solve_time_s`` is that call's wall time (build, relaxation and solve). The result vector is a
    new array [u_r(k) + ũ(k) (4); ũ(k) (4); z (nz); P·z + f (N·n)] (``QpResult.z`` is a view of it).
    """
    result = np.empty(fast.result_size)
    t0 = time.perf_counter()
    values = fast.step(x_error, u_prev, u_ref, x_ref, acceleration, result, heading)
    hard, c = fused_result(fast, values, result, time.perf_counter() - t0)
    return hard, c, result


def fused_result(fast: FastQp, values: list[float], result: NDArray[np.float64], elapsed: float
                 ) -> tuple[QpResult, float]:
    """(QpResult, c) from the fused step's ``out`` entries ``values`` (``QpResult.z`` is a view of ``result``)."""
    c, by, exitflag, iterations, n_active, violation, objective, feasible, _ = values
    z = result[8:8 + fast.nz]
    if by == 0.0:
        return QpResult.new(z, QpStatus.OPTIMAL, QpBackend.DAQP, 0, elapsed, objective, int(n_active), violation,
                            UNCONSTRAINED), c
    if by != 1.0:
        raise RuntimeError("the fused step needs FastQp.bind_daqp to have succeeded")
    status, detail = DAQP_STATUS.get(int(exitflag), (QpStatus.NUMERICAL_ERROR, f"exitflag {int(exitflag)}"))
    detail = "daqp: " + detail
    if status is QpStatus.OPTIMAL and feasible == 0.0:
        status = QpStatus.CHECK_FAILED
        detail = f"{detail}; primal violation {violation:.3g} above tolerance"
    if not math.isfinite(violation):
        objective = math.nan
    return QpResult.new(z, status, QpBackend.DAQP, int(iterations), elapsed, objective, int(n_active), violation,
                        detail), c
