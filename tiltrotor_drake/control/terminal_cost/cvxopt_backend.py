"""The cvxopt backends: ``conelp`` on the program's LMI data, with a structured or dense KKT solver.

cvxopt is GPL-3 and an optional extra (``pip install tiltrotor_drake[sdp]``); it is imported
only when a solve needs it. :class:`_StructuredKkt` forms the Schur complement of the
interior-point steps from the Kronecker structure of the LMI blocks; :func:`single_threaded_blas`
keeps OpenBLAS to one thread during the solve.
"""

from __future__ import annotations

import contextlib
import ctypes
import glob
import importlib.util
from pathlib import Path

import numpy as np
import scipy.linalg
import scipy.sparse
from numpy.typing import NDArray

from tiltrotor_drake.control.terminal_cost.formulation import (
    MatrixVariable,
    StructuredLmi,
    TerminalCostProgram,
    lmi_min_eigenvalues,
    program_lmis,
)

#: cvxopt stopping tolerances. The normal equations of this SDP lose accuracy once the relative
#: gap is ~1e-4 (the iterates then wander), so ask for what double precision delivers here:
#: feasibility 1e-6 and an objective within 0.1 % of the optimum. The decrease and stability
#: of the design are verified independently afterwards.
CVXOPT_TOLERANCES = {"abstol": 1e-7, "reltol": 1e-3, "feastol": 1e-6}
#: Residuals accepted when cvxopt stops with status 'unknown' at its accuracy limit.
NEAR_OPTIMAL_TOLERANCES = {"primal_infeasibility": 1e-5, "dual_infeasibility": 1e-3, "relative_gap": 1e-3}


def _import_cvxopt():
    try:
        import cvxopt  # noqa: F401  (optional extra `sdp`, GPL-3)
        from cvxopt import solvers
    except ImportError as err:  # pragma: no cover - depends on the environment
        raise ImportError(
            "The terminal-cost SDP backend needs cvxopt (GPL-3), an optional extra: "
            "pip install 'tiltrotor_drake[sdp]' (or pip install cvxopt), "
            "or use a cached design / another SdpBackend."
        ) from err
    return cvxopt, solvers


_CLIP = 1e-15


class _StructuredKkt:
    """KKT solver for cvxopt's conelp exploiting G(x) = Σ sym(L X Rᵀ) per LMI block.

    With the NT scaling W_k(Z) = r_kᵀ Z r_k of block k and S_k = rti_k rti_kᵀ, the reduced
    system is H·u_x = b_x + Gᵀ(S b_z S) with H_pq = Σ_k ⟨G_kp, S_k G_kq S_k⟩; for terms
    sym(L X Rᵀ), sym(L' X' R'ᵀ) the Hessian block (over vec X, vec X') is
    2·kron(R'ᵀSR, LᵀSL') + 2·kron(L'ᵀSR, LᵀSR')·T (T: vec X' → vec X'ᵀ).
    """

    def __init__(self, structured: list[StructuredLmi], variables: dict[str, MatrixVariable], num_vars: int, G, dims):
        self._blocks = [lmi.merged() for lmi in structured]
        self._G = G
        self._dims = dims
        # full vector: concatenation of vec(X) (column-major) per variable
        self._offsets: dict[str, int] = {}
        self._shapes: dict[str, tuple[int, int]] = {}
        rows, cols = [], []
        off = 0
        for name, var in variables.items():
            r, c = var.index.shape
            self._offsets[name], self._shapes[name] = off, (r, c)
            cols.append(var.index.reshape(-1, order="F"))
            rows.append(off + np.arange(r * c))
            off += r * c
        rows_a, cols_a = np.concatenate(rows), np.concatenate(cols)
        self._nfull = off
        self._T = scipy.sparse.csr_matrix((np.ones(rows_a.size), (rows_a, cols_a)), shape=(off, num_vars))
        self._perm: dict[str, NDArray[np.int64]] = {}
        for name, (r, c) in self._shapes.items():
            q = np.empty(r * c, dtype=np.int64)
            for i in range(r):
                for j in range(c):
                    q[i + j * r] = j + i * c
            self._perm[name] = q
        self._m = num_vars

    def hessian(self, rti_list: list[NDArray]) -> NDArray[np.float64]:
        """H over the decision variables for the block scalings rti_k (see the class docstring).

        Products LᵀSL' are formed as (rtiᵀL)ᵀ(rtiᵀL') (Gram form, S = rti·rtiᵀ never formed),
        which keeps the accuracy of the dense solver near the optimum where S is ill-conditioned.

        The Kronecker products of all blocks are summed per (variable, variable, kind) with one
        matrix product: Σ_k kron(P_k, Q_k) = reshuffle(Σ_k vec(P_k) vec(Q_k)ᵀ).
        """
        groups: dict[tuple[str, str, bool], tuple[list[NDArray], list[NDArray]]] = {}
        for terms, rti in zip(self._blocks, rti_list):
            Lh = [rti.T @ t.L for t in terms]
            Rh = [rti.T @ t.R for t in terms]
            for a, ta in enumerate(terms):
                for b, tb in enumerate(terms):
                    plain = groups.setdefault((ta.var, tb.var, False), ([], []))
                    plain[0].append(Rh[a].T @ Rh[b])  # c_a × c_b: (R_bᵀ S R_a)ᵀ
                    plain[1].append(Lh[a].T @ Lh[b])  # r_a × r_b: L_aᵀ S L_b
                    cross = groups.setdefault((ta.var, tb.var, True), ([], []))
                    cross[0].append(Rh[a].T @ Lh[b])  # c_a × r_b: (L_bᵀ S R_a)ᵀ
                    cross[1].append(Lh[a].T @ Rh[b])  # r_a × c_b: L_aᵀ S R_b
        Hf = np.zeros((self._nfull, self._nfull))
        for (va, vb, is_cross), (Ps, Qs) in groups.items():
            p0, q0 = Ps[0].shape, Qs[0].shape
            P = np.stack(Ps).reshape(len(Ps), -1)
            Q = np.stack(Qs).reshape(len(Qs), -1)
            summed = (P.T @ Q).reshape(p0[0], p0[1], q0[0], q0[1]).transpose(0, 2, 1, 3)
            blk = 2.0 * summed.reshape(p0[0] * q0[0], p0[1] * q0[1])
            if is_cross:
                blk = blk[:, self._perm[vb]]
            oa, ob = self._offsets[va], self._offsets[vb]
            Hf[oa : oa + blk.shape[0], ob : ob + blk.shape[1]] += blk
        T = self._T
        return np.asarray((T.T @ (T.T @ Hf).T).T)

    def __call__(self, W):
        from cvxopt import matrix, misc  # optional extra `sdp`

        rti = [np.array(r) for r in W["rti"]]
        H = self.hessian(rti)
        H = 0.5 * (H + H.T)
        try:
            chol = scipy.linalg.cho_factor(H, lower=True, check_finite=False)
            solve_h = lambda rhs: scipy.linalg.cho_solve(chol, rhs, check_finite=False)
        except np.linalg.LinAlgError:
            # Near the optimum H is ill-conditioned beyond double precision and rounding makes it
            # indefinite; the Gram form used by dense solvers is PSD by construction. Restore
            # that: clip the spectrum (cvxopt's iterative refinement corrects the rest).
            w, V = np.linalg.eigh(H)
            w = np.maximum(w, _CLIP * w[-1])
            solve_h = lambda rhs: V @ ((V.T @ rhs) / w)
        dims, G = self._dims, self._G
        sizes = dims["s"]

        def blocks(vec: NDArray) -> list[NDArray]:
            out, off = [], 0
            for N in sizes:
                Z = vec[off : off + N * N].reshape(N, N, order="F")
                Zl = np.tril(Z)
                out.append(Zl + np.tril(Z, -1).T)
                off += N * N
            return out

        def solve(x, y, z):
            bx = np.array(x).ravel()
            bz = blocks(np.array(z).ravel())
            scaled = np.concatenate([(r @ ((r.T @ Z @ r) @ r.T)).ravel(order="F") for r, Z in zip(rti, bz)])
            gt = matrix(0.0, (self._m, 1))
            misc.sgemv(G, matrix(scaled), gt, dims, trans="T")
            ux = solve_h(bx + np.array(gt).ravel())
            gx = matrix(0.0, (sum(N * N for N in sizes), 1))
            misc.sgemv(G, matrix(ux), gx, dims, trans="N")
            gxb = blocks(np.array(gx).ravel())
            v = np.concatenate([(r.T @ (Gx - Z) @ r).ravel(order="F") for r, Gx, Z in zip(rti, gxb, bz)])
            x[:] = matrix(ux)
            z[:] = matrix(v)

        return solve


_OPENBLAS_THREAD_FUNCTIONS = (
    ("scipy_openblas_set_num_threads64_", "scipy_openblas_get_num_threads64_"),
    ("scipy_openblas_set_num_threads", "scipy_openblas_get_num_threads"),
    ("openblas_set_num_threads", "openblas_get_num_threads"),
)


@contextlib.contextmanager
def single_threaded_blas():
    """Run the block with one BLAS thread (numpy's, scipy's and cvxopt's OpenBLAS).

    The SDP's dense kernels are small (≤ 520²); on a 2-core machine that is also running
    other work, OpenBLAS threads contend and a 400×400 Cholesky takes 14 ms instead of 1 ms
    (the whole 24-state solve 17 s instead of 4 s). Uses threadpoolctl when installed,
    otherwise OpenBLAS's own thread-count functions through ctypes.
    """
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        threadpool_limits = None
    if threadpool_limits is not None:
        with threadpool_limits(limits=1, user_api="blas"):
            yield
        return
    restore = []
    for package in ("numpy", "scipy", "cvxopt"):
        spec = importlib.util.find_spec(package)
        if spec is None or not spec.submodule_search_locations:
            continue
        libs_dir = Path(list(spec.submodule_search_locations)[0]).parent / f"{package}.libs"
        for path in glob.glob(str(libs_dir / "*openblas*.so*")):
            try:
                lib = ctypes.CDLL(path)
            except OSError:
                continue
            for set_name, get_name in _OPENBLAS_THREAD_FUNCTIONS:
                if hasattr(lib, set_name) and hasattr(lib, get_name):
                    setter, getter = getattr(lib, set_name), getattr(lib, get_name)
                    setter.argtypes, getter.restype = [ctypes.c_int], ctypes.c_int
                    restore.append((setter, getter()))
                    setter(1)
                    break
    try:
        yield
    finally:
        for setter, count in restore:
            setter(count)


def solve_cvxopt(tcp: TerminalCostProgram, structured: bool, verbose: bool) -> tuple[NDArray, str, dict]:
    with single_threaded_blas():
        return _solve_cvxopt_impl(tcp, structured, verbose)


def _solve_cvxopt_impl(tcp: TerminalCostProgram, structured: bool, verbose: bool) -> tuple[NDArray, str, dict]:
    cvxopt, solvers = _import_cvxopt()
    F0s, Fs, c = program_lmis(tcp.prog)
    m = c.size
    # cvxopt: h − G x ⪰ 0 with G_p = −F_p, h = F₀ (full symmetric columns, column-major)
    rows, cols, vals = [], [], []
    offset = 0
    for F in Fs:
        N = F.shape[1]
        p, i, j = np.nonzero(F)
        rows.append(offset + i + j * N)
        cols.append(p)
        vals.append(-F[p, i, j])
        offset += N * N
    G = cvxopt.spmatrix(np.concatenate(vals).tolist(), np.concatenate(rows).tolist(), np.concatenate(cols).tolist(), size=(offset, m))
    h = cvxopt.matrix(np.concatenate([F0.ravel(order="F") for F0 in F0s]))
    dims = {"l": 0, "q": [], "s": [F0.shape[0] for F0 in F0s]}
    options = {"show_progress": verbose, "maxiters": 60, "refinement": 3 if structured else 1, **CVXOPT_TOLERANCES}
    kkt = _StructuredKkt(tcp.structured, tcp.variables, m, G, dims) if structured else "chol"
    sol = solvers.conelp(cvxopt.matrix(c), G, h, dims, kktsolver=kkt, options=options)
    x = np.array(sol["x"]).ravel() if sol["x"] is not None else np.full(m, np.nan)
    residuals = {
        "primal_infeasibility": sol.get("primal infeasibility"),
        "dual_infeasibility": sol.get("dual infeasibility"),
        "gap": sol.get("gap"),
        "relative_gap": sol.get("relative gap"),
        "iterations": sol.get("iterations"),
    }
    if np.all(np.isfinite(x)):
        residuals["lmi_min_eigenvalues"] = lmi_min_eigenvalues(F0s, Fs, x)
    return x, str(sol["status"]), residuals


def near_optimal(residuals: dict) -> bool:
    for key, tol in NEAR_OPTIMAL_TOLERANCES.items():
        value = residuals.get(key)
        if value is None or not (abs(value) <= tol):
            return False
    return True

