"""control/kernel_call.py: the compiled entry point numba keeps per signature, and KernelCall on top of it."""

from __future__ import annotations

import numba
import numpy as np
import pytest
from numba.core import dispatcher

from tiltrotor_drake.control.kernel_call import KernelCall, compiled_entry


def _internal(what: str) -> str:
    return (f"numba {numba.__version__}: {what} is not as tiltrotor_drake/control/kernel_call.py expects; "
            "KernelCall would fall back to numba's dispatch (or fail): remove it or follow numba")


@numba.njit(cache=False)
def _axpy(a, x, y, n, out):
    """out = a·x + y over the first n entries; returns their sum (float64 and int64 arrays, scalars)."""
    total = 0.0
    for i in range(n):
        out[i] = a[0] * x[i] + y[i]
        total += out[i]
    return total


def _args(seed: int):
    rng = np.random.default_rng(seed)
    return (np.array([rng.standard_normal()]), rng.standard_normal(6), rng.standard_normal(6), np.int64(5),
            np.zeros(6))


def test_dispatcher_overloads_map_the_argument_types_to_an_entry_point():
    """What compiled_entry reads: Dispatcher.overloads, a dict keyed by the tuple of numba.typeof of the arguments,
    whose values have a callable entry_point."""
    args = _args(0)
    _axpy(*args)
    overloads = getattr(_axpy, "overloads", None)
    assert isinstance(overloads, dict), _internal("numba.core.dispatcher.Dispatcher.overloads (a dict)")
    key = tuple(numba.typeof(a) for a in args)
    assert key in overloads, _internal("the keys of Dispatcher.overloads (tuples of numba.typeof of the arguments)")
    assert callable(getattr(overloads[key], "entry_point", None)), \
        _internal("Dispatcher.overloads[signature].entry_point (a callable)")
    assert isinstance(_axpy, dispatcher.Dispatcher)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_entry_point_gives_what_the_dispatcher_gives(seed):
    args = _args(seed)
    expected = _axpy(*args)
    expected_out = args[-1].copy()
    entry = compiled_entry(_axpy, args)
    assert entry is not None, _internal("Dispatcher.overloads after a call")
    args[-1][:] = 0.0
    assert entry(*args) == expected
    np.testing.assert_array_equal(args[-1], expected_out)


def test_kernel_call_dispatches_once_then_calls_the_entry_point():
    @numba.njit(cache=False)
    def scaled(x, out):
        out[:] = 2.0 * x
        return out.sum()

    call = KernelCall(scaled)
    x, out = np.arange(4.0), np.zeros(4)
    assert call.entry is None
    assert call(x, out) == 12.0
    assert call.entry is compiled_entry(scaled, (x, out)) and call.entry is not scaled
    assert call(x + 1.0, out) == 20.0 and out.tolist() == [2.0, 4.0, 6.0, 8.0]


def test_kernel_call_of_a_plain_callable_keeps_calling_it():
    call = KernelCall(lambda a, b: a + b)
    assert call(1, 2) == 3 and call.entry is call.kernel and call(3, 4) == 7
