"""DAQP's C entry point ``daqp_quadprog`` called from numba kernels (no Python in the solve).

The ``daqp`` Python package is a Cython extension whose shared library exports DAQP's C
API. :func:`quadprog_address` finds ``daqp_quadprog(DAQPResult*, DAQPProblem*,
DAQPSettings*)`` in it; :class:`CDaqp` lays out the three structs (ctypes, the layouts of
DAQP's ``types.h`` and ``api.h``) over buffers that live as long as it does, so a numba
kernel only passes three addresses (:func:`call3`). The settings are DAQP's own defaults
(``daqp_default_settings``) with the fields that ``daqp.solve`` sets itself (time limit 0,
automatic equality reduction, presolve) and the caller's iteration limit: the C path and
``daqp.solve`` return the same numbers on the same QP, which the tests check bit for bit.

The struct layouts are those of the DAQP releases in :data:`ABI_VERSIONS`; for any other
installed version :func:`quadprog_address` returns ``None`` and callers use ``daqp.solve``.
``TILTROTOR_DAQP_C=0`` in the environment also turns the C path off.
"""

from __future__ import annotations

import ctypes
import functools
import importlib.metadata
import os

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

#: DAQP releases whose ``DAQPProblem``, ``DAQPSettings`` and ``DAQPResult`` match the structs below.
ABI_VERSIONS: frozenset[str] = frozenset({"0.11.0"})

#: DAQP's "no bound" (``DAQP_INF``).
DAQP_INF = 1e30


class DaqpProblem(ctypes.Structure):
    """``DAQPProblem`` of DAQP 0.11 (types.h)."""

    _fields_ = [
        ("n", ctypes.c_int), ("m", ctypes.c_int), ("ms", ctypes.c_int),
        ("H", ctypes.c_void_p), ("f", ctypes.c_void_p), ("A", ctypes.c_void_p),
        ("bupper", ctypes.c_void_p), ("blower", ctypes.c_void_p), ("sense", ctypes.c_void_p),
        ("break_points", ctypes.c_void_p), ("nh", ctypes.c_int), ("problem_type", ctypes.c_int),
    ]


class DaqpSettings(ctypes.Structure):
    """``DAQPSettings`` of DAQP 0.11 (types.h)."""

    _fields_ = [
        ("primal_tol", ctypes.c_double), ("dual_tol", ctypes.c_double), ("zero_tol", ctypes.c_double),
        ("pivot_tol", ctypes.c_double), ("progress_tol", ctypes.c_double),
        ("cycle_tol", ctypes.c_int), ("iter_limit", ctypes.c_int), ("fval_bound", ctypes.c_double),
        ("eps_prox", ctypes.c_double), ("eta_prox", ctypes.c_double), ("rho_soft", ctypes.c_double),
        ("rel_subopt", ctypes.c_double), ("abs_subopt", ctypes.c_double), ("sing_tol", ctypes.c_double),
        ("refactor_tol", ctypes.c_double), ("time_limit", ctypes.c_double), ("w_soft", ctypes.c_double),
        ("eq_reduction", ctypes.c_int), ("presolve", ctypes.c_int),
    ]


class DaqpResult(ctypes.Structure):
    """``DAQPResult`` of DAQP 0.11 (api.h)."""

    _fields_ = [
        ("x", ctypes.c_void_p), ("lam", ctypes.c_void_p), ("fval", ctypes.c_double),
        ("soft_slack", ctypes.c_double), ("exitflag", ctypes.c_int), ("iter", ctypes.c_int),
        ("nodes", ctypes.c_int), ("solve_time", ctypes.c_double), ("setup_time", ctypes.c_double),
    ]


#: Offsets of the result fields a kernel reads, in units of their own type (float64 / int32 views).
RESULT_FVAL = DaqpResult.fval.offset // 8
RESULT_EXITFLAG = DaqpResult.exitflag.offset // 4
RESULT_ITER = DaqpResult.iter.offset // 4


def installed_version() -> str | None:
    """The installed ``daqp`` distribution's version, or ``None``."""
    try:
        return importlib.metadata.version("daqp")
    except importlib.metadata.PackageNotFoundError:
        return None


@functools.cache
def _library() -> ctypes.CDLL | None:
    if os.environ.get("TILTROTOR_DAQP_C", "1") == "0" or installed_version() not in ABI_VERSIONS:
        return None
    import daqp

    try:
        lib = ctypes.CDLL(daqp.__file__)
        lib.daqp_quadprog.restype = None
        lib.daqp_default_settings.restype = None
    except (OSError, AttributeError):
        return None
    return lib


def available() -> bool:
    """Whether the C path can be used (a known DAQP release, not switched off)."""
    return _library() is not None


def quadprog_address() -> int | None:
    """Address of ``daqp_quadprog`` in the loaded ``daqp`` extension, or ``None`` (see the module docstring)."""
    lib = _library()
    return None if lib is None else ctypes.cast(lib.daqp_quadprog, ctypes.c_void_p).value


def default_settings(iteration_limit: int) -> DaqpSettings:
    """DAQP's defaults with the fields ``daqp.solve`` sets itself, and ``iter_limit``."""
    lib = _library()
    if lib is None:
        raise RuntimeError("the DAQP C path is not available (see tiltrotor_drake.control.daqp_c)")
    s = DaqpSettings()
    lib.daqp_default_settings(ctypes.byref(s))
    s.iter_limit = int(iteration_limit)
    s.time_limit = 0.0
    s.eq_reduction = 0  # DAQP_EQ_REDUCTION_AUTO, daqp.solve's default
    s.presolve = 1
    return s


def _address(array: np.ndarray) -> int:
    return 0 if array.size == 0 else int(array.ctypes.data)


class CDaqp:
    """The three structs of one QP size over fixed buffers (kept alive here).

    Parameters
    ----------
    H (n, n), f (n), A (mA, n) C-contiguous float arrays; bupper, blower (m) with the
    first m − mA entries simple bounds (DAQP's convention); x (n), lam (m) outputs;
    sense (m) int32 working-set flags; iteration_limit; ``result``, optionally, the float64
    memory the result struct lives in (e.g. a slice of a kernel's work buffer).

    :attr:`addresses` is int64 [daqp_quadprog, result, problem, settings]; :attr:`fval`
    and :attr:`flags` are float64 / int32 views of the result struct (fields at
    :data:`RESULT_FVAL`, :data:`RESULT_EXITFLAG`, :data:`RESULT_ITER`).
    """

    def __init__(self, H, f, A, bupper, blower, x, lam, sense, iteration_limit: int,
                 result: np.ndarray | None = None) -> None:
        fn = quadprog_address()
        if fn is None:
            raise RuntimeError("the DAQP C path is not available (see tiltrotor_drake.control.daqp_c)")
        for name, arr, dtype in (("H", H, np.float64), ("f", f, np.float64), ("A", A, np.float64),
                                 ("bupper", bupper, np.float64), ("blower", blower, np.float64),
                                 ("x", x, np.float64), ("lam", lam, np.float64), ("sense", sense, np.int32)):
            if arr.dtype != dtype or not arr.flags.c_contiguous:
                raise ValueError(f"CDaqp: {name} must be a C-contiguous {np.dtype(dtype).name} array")
        n, m = int(f.shape[0]), int(bupper.shape[0])
        mA = int(A.shape[0]) if A.ndim == 2 else 0
        self._keep = (H, f, A, bupper, blower, x, lam, sense)
        self.problem = DaqpProblem(n, m, m - mA, _address(H), _address(f), _address(A) if mA else 0,
                                   _address(bupper) if m else 0, _address(blower) if m else 0,
                                   _address(sense) if m else 0, 0, 0, 0)
        self.settings = default_settings(iteration_limit)
        size = ctypes.sizeof(DaqpResult) // 8 + 1
        if result is None:
            result = np.zeros(size)
        if result.dtype != np.float64 or not result.flags.c_contiguous or result.size < size:
            raise ValueError(f"CDaqp: result must be a C-contiguous float64 array of at least {size} entries")
        self._result_buffer = result
        self.result = DaqpResult.from_address(self._result_buffer.ctypes.data)
        self.result.x = _address(x)
        self.result.lam = _address(lam) if m else 0
        self.fval = self._result_buffer
        self.flags = self._result_buffer.view(np.int32)
        self.addresses = np.array([fn, self._result_buffer.ctypes.data, ctypes.addressof(self.problem),
                                   ctypes.addressof(self.settings)], dtype=np.int64)


@intrinsic
def call3(typingctx, fn, a, b, c):
    """``fn(a, b, c)`` for a C function ``void fn(void*, void*, void*)`` given as integer addresses."""
    if not all(isinstance(t, types.Integer) for t in (fn, a, b, c)):
        return None
    sig = types.void(fn, a, b, c)

    def codegen(context, builder, signature, args):
        ptr = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [ptr, ptr, ptr])
        target = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(target, [builder.inttoptr(v, ptr) for v in args[1:]])
        return context.get_dummy_value()

    return sig, codegen
