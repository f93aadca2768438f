"""Property-based tests of angle wrapping: the wrap's range and period, the numba copy of it, the branch
choice of the heading table, and heading-error metrics that do not see whole turns.

The invariants come from the definition of a wrapped angle (w ≡ a mod 2π, w in (−π, π]), not from the
code's output."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from tiltrotor_drake.control import fast_heading, heading
from tiltrotor_drake.experiments import metrics
from tiltrotor_drake.model.params import COORDINATE_NAMES, INPUT_NAMES, STATE_NAMES
from tiltrotor_drake.model.trajectory_heading import HeadingTable, nearest_branch

TWO_PI = 2.0 * math.pi
FAST = settings(max_examples=200, deadline=None, derandomize=True, database=None)
LIGHT = settings(max_examples=50, deadline=None, derandomize=True, database=None)  # for the costlier examples

angles = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False, allow_infinity=False)
turns = st.integers(min_value=-200, max_value=200)


def _same_angle(a: float, b: float, tol: float) -> bool:
    """a ≡ b (mod 2π) within ``tol`` [rad]."""
    return abs(math.remainder(a - b, TWO_PI)) <= tol


def _rounding(a: float) -> float:
    """A bound on the rounding of a − 2πk for |a| up to ``a`` (a few ulp of the larger operand)."""
    return 8.0 * np.spacing(max(abs(a), TWO_PI))


@FAST
@given(angles)
@example(math.pi)
@example(-math.pi)
@example(3 * math.pi)
def test_wrap_lies_in_minus_pi_exclusive_pi_inclusive_and_is_the_same_angle(a):
    w = heading.wrap_angle(a)
    assert -math.pi <= w <= math.pi
    # −π itself is excluded (π and −π map to π), up to the rounding of an angle within an ulp of an odd
    # multiple of π other than the floats π and −π themselves
    assert w > -math.pi or (abs(a) != math.pi and _same_angle(a, math.pi, _rounding(a)))
    assert _same_angle(w, a, _rounding(a))


@FAST
@given(angles, turns)
def test_wrap_is_2pi_periodic(a, k):
    shifted = a + TWO_PI * k
    wa, wk = heading.wrap_angle(a), heading.wrap_angle(shifted)
    tol = _rounding(shifted) + _rounding(a)
    # equal as angles; as numbers too, except where the two land on either side of the ±π cut
    assert _same_angle(wa, wk, tol)
    if abs(abs(wa) - math.pi) > tol:
        assert abs(wa - wk) <= tol


@FAST
@given(st.floats(min_value=-math.pi, max_value=math.pi, exclude_min=True))
def test_wrap_leaves_an_angle_already_in_range_untouched(a):
    assert heading.wrap_angle(a) == a  # bit for bit: a ψ_r = 0 run sees the very errors it computes


@FAST
@given(st.lists(angles, min_size=1, max_size=30))
def test_wrap_of_an_array_is_the_wrap_of_each_entry_and_the_numba_copy_agrees_bit_for_bit(values):
    arr = np.array(values)
    wrapped = heading.wrap_angle(arr)
    for v, w in zip(values, wrapped):
        assert w == heading.wrap_angle(v)
        assert fast_heading._wrap(v) == w


@FAST
@given(st.floats(min_value=-50.0, max_value=50.0), st.floats(min_value=-3.1, max_value=3.1))
def test_nearest_branch_unwraps_a_wrapped_angle_back_onto_a_close_guess(psi, offset):
    """unwrap(wrap(ψ)) = ψ whenever the guess is within π of ψ (here |offset| ≤ 3.1 rad)."""
    guess = psi + offset
    back = nearest_branch(np.array([heading.wrap_angle(psi)]), np.array([guess]))[0]
    assert abs(back - psi) <= _rounding(psi) + _rounding(guess)


@FAST
@given(st.floats(min_value=-0.9, max_value=0.9), st.floats(min_value=-5.0, max_value=5.0),
       st.floats(min_value=0.0, max_value=30.0))
def test_heading_table_follows_a_heading_ramp_through_every_wrap(rate, start, t):
    """A heading ramp ψ = ψ₀ + r·t tabulated wrapped on a 0.05 s grid is recovered unwrapped at any time."""
    times = np.arange(0.0, 30.05, 0.05)
    table = HeadingTable(times, np.arctan2(np.sin(start + rate * times), np.cos(start + rate * times)))
    truth = start + rate * t
    got = table.unwrap(np.array([t]), np.array([heading.wrap_angle(truth)]))[0]
    # np.unwrap keeps the first sample's branch: the table's branch is that of atan2(ψ₀)
    assert abs(got - (truth - (start - heading.wrap_angle(start)))) < 1e-9


@LIGHT
@given(st.lists(st.floats(min_value=-0.5, max_value=0.5), min_size=20, max_size=20),
       st.lists(st.floats(min_value=-20.0, max_value=20.0), min_size=20, max_size=20), turns)
def test_world_error_ignores_whole_turns_of_every_angle(offsets, reference, k):
    x_ref = np.array(reference)
    x = x_ref + np.array(offsets)
    turned = x.copy()
    turned[3:10] += TWO_PI * k
    e0, ek = heading.world_error(x, x_ref), heading.world_error(turned, x_ref)
    np.testing.assert_allclose(ek, e0, rtol=0, atol=1e-9)
    np.testing.assert_allclose(e0, np.array(offsets), rtol=0, atol=1e-9)  # small errors come out as they went in


def _frame(psi: np.ndarray, psi_ref: np.ndarray) -> pd.DataFrame:
    n = len(psi)
    data = {"time": 0.01 * np.arange(n)}
    data.update({name: np.zeros(n) for name in STATE_NAMES})
    data.update({f"{c}_ref": np.zeros(n) for c in COORDINATE_NAMES})
    data.update({u: np.full(n, 5.0) for u in INPUT_NAMES})
    data["psi"], data["psi_ref"] = psi, psi_ref
    return pd.DataFrame(data)


@LIGHT
@given(st.lists(st.floats(min_value=-1.0, max_value=1.0), min_size=1, max_size=40),
       st.floats(min_value=-10.0, max_value=10.0), turns)
def test_heading_error_metrics_ignore_whole_turns_of_the_heading(errors, reference, k):
    """ψ and ψ + 2πk are the same heading: the MSE of ψ̃ and the final heading error do not change, and
    for errors inside (−π, π] they are the closed forms mean(ψ̃²) and |ψ̃(end)|."""
    e = np.array(errors)
    psi_ref = reference + 0.1 * np.arange(len(e))
    base, turned = ({"mse_psi": metrics.mse(f)["psi"], **metrics.final_error(f)} for f in (
        _frame(psi_ref + e, psi_ref), _frame(psi_ref + e + TWO_PI * k, psi_ref)))
    tol = 1e-9 * (1 + abs(k))
    assert abs(base["mse_psi"] - float(np.mean(e**2))) <= tol
    assert abs(turned["mse_psi"] - base["mse_psi"]) <= tol
    assert abs(base["final_heading_error_rad"] - abs(e[-1])) <= tol
    assert abs(turned["final_heading_error_rad"] - base["final_heading_error_rad"]) <= tol


@pytest.mark.parametrize("angle", [np.nextafter(math.pi, 4.0), 3.0 * math.pi, -math.pi, -3.0 * math.pi])
def test_the_wrap_is_in_its_half_open_range_at_pi(angle):
    """(−π, π]: the angles whose mod rounds to 2π (just above π, odd multiples of π) wrap to π, not −π."""
    assert heading.wrap_angle(angle) == math.pi and fast_heading._wrap(angle) == math.pi
