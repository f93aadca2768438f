"""Tests that hang on purpose, for the harness's own test (not collected by a plain ``pytest``: the file name
does not start with ``test_``; the harness names them explicitly)."""

import os
import time

from tests.mutation.harness import RUN_KIND

#: The harness's test mutates this line (any edit would do: what decides the outcome is where the test runs).
PROBE = "unmutated"


def test_hangs_only_in_a_fork_server_child():
    """Hangs in a fork server's child, fails (kills the mutation) in a new interpreter."""
    if os.environ.get(RUN_KIND) == "fork":
        time.sleep(3600)
    assert PROBE == "unmutated"


def test_hangs_everywhere():
    time.sleep(3600)


def _noise(seed: int, n: int = 30_000) -> bytes:
    import random

    return random.Random(seed).randbytes(n)


def test_two_long_byte_strings_are_equal():
    """Fails, mutated, on an assert that pytest on a CI machine (CI set) explains by a full difflib diff of the
    two strings' reprs: minutes for strings this long; elsewhere, or with CI unset, at once."""
    assert _noise(0 if PROBE == "unmutated" else 1) == _noise(0)
