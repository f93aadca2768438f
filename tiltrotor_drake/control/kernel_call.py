"""Calling a compiled numba kernel through its compiled entry point, without numba's per-call dispatch.

numba's dispatcher types every argument on every call before it finds the compiled code: about
0.25 µs for the 9 array arguments of the hard-QP step and 0.35 µs for the 11 of the controller
sample, on calls of 10 to 16 µs (medians of interleaved rounds on the development machine).
:class:`KernelCall` calls the compiled entry point instead from its second call on
(:func:`compiled_entry`); its own Python call costs about 0.14 µs of that saving. The entry
point is numba's ``Dispatcher.overloads[signature].entry_point``, not a documented API: this
module is the one place that uses it, and ``tests/test_kernel_call.py`` checks its shape and
names numba's version when it changes. This module defines no kernel, so editing it recompiles none.
"""

from __future__ import annotations

import numba


def compiled_entry(dispatcher, args: tuple):
    """The entry point of numba ``dispatcher`` compiled for the types of ``args`` (None if it has none).

    It converts what it is given by its compiled signature and checks no more than an array's
    item size: pass only arrays of exactly those types — float64 or int64, 1-D, C-contiguous,
    as :meth:`~tiltrotor_drake.control.fast_qp.FastQp.step` and the MPC's checked inputs are.
    """
    overloads = getattr(dispatcher, "overloads", None)  # None: not a numba dispatcher (e.g. a test's stand-in)
    compiled = None if overloads is None else overloads.get(tuple(numba.typeof(a) for a in args))
    return None if compiled is None else compiled.entry_point


class KernelCall:
    """``kernel(*args)``: the first call through numba's dispatcher (which compiles or loads the kernel), the
    next ones through the entry point compiled for that call's argument types (``kernel`` itself if there is
    none). For a caller that passes the same kinds of arrays every time."""

    __slots__ = ("kernel", "entry")

    def __init__(self, kernel) -> None:
        self.kernel = kernel
        #: The compiled entry point once the kernel has run (or the kernel itself), else None.
        self.entry = None

    def __call__(self, *args):
        entry = self.entry
        if entry is not None:
            return entry(*args)
        out = self.kernel(*args)
        self.entry = compiled_entry(self.kernel, args) or self.kernel
        return out
