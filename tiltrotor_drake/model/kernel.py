"""The numba-compiled model kernel, loaded once with a message before its first compilation.

numba compiles :mod:`tiltrotor_drake.model._generated_model_float` the first time it is called
(about 15 s; the u_r kernel of :mod:`tiltrotor_drake.model.reference_grid`, which inlines the
model terms, about as long again) and caches the machine code next to the module; later processes load the
cache in well under a second. :func:`float_kernel` says so on stderr when no cache is
found, compiles right away and reports the time, so that no run sits silent.
"""

from __future__ import annotations

import sys
import time
from types import ModuleType

from tiltrotor_drake._numba_cache import has_cache_index

_loaded: ModuleType | None = None

MESSAGE = "tiltrotor_drake: compiling the model kernel once, ~25 s; cached afterwards"


#: Whether numba has an on-disk cache index for a dispatcher (numba's internals stay in ``_numba_cache``).
_is_cached = has_cache_index


def float_kernel() -> ModuleType:
    """``_generated_model_float``, compiled (with a one-line message when it was not cached)."""
    global _loaded
    if _loaded is not None:
        return _loaded
    import numpy as np

    from tiltrotor_drake.model import _generated_model_float as kernel
    from tiltrotor_drake.model import _reference_kernel  # the reference grid's u_r: inlines model_terms

    functions = (kernel.model_terms, kernel.state_derivative, kernel.checked_state_derivative,
                 _reference_kernel.reference_inputs)
    if not all(_is_cached(f) for f in functions):
        print(MESSAGE, file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        _warm(kernel, np)
        print(f"tiltrotor_drake: model kernel compiled in {time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)
    _loaded = kernel
    return kernel


def _warm(kernel: ModuleType, np) -> None:
    from tiltrotor_drake.model.params import TiltrotorParams

    params = TiltrotorParams()
    p = np.asarray(params.as_vector(), dtype=float)
    kernel.model_terms(np.zeros(10), np.zeros(10), p)
    mu = np.asarray(params.friction, dtype=float)
    kernel.state_derivative(np.zeros(20), np.zeros(4), np.zeros(10), p, mu)
    kernel.checked_state_derivative(np.zeros(20), np.zeros(4), np.zeros(10), p, mu, np.empty(20))
    from tiltrotor_drake.model import _reference_kernel

    _reference_kernel.reference_inputs(np.zeros((1, 27)), np.zeros((1, 10)), p, mu)  # rows (n, 27), q̈_r (n, 10)
