"""The terminal-cost section: the LMI's solve time per backend and the cache hit."""

from __future__ import annotations

import os
import tempfile
import time

from tiltrotor_drake.control.linearization import ModelKind, default_weights
from tiltrotor_drake.control.terminal_cost import (
    CACHE_ENV,
    SdpBackend,
    TerminalCostSettings,
    cache_dir,
    cache_filename,
    design_key,
    save_design,
    solve_terminal_cost,
)
from tiltrotor_drake.model.params import TiltrotorParams


def bench_terminal_cost(quick: bool = False, full: bool = False) -> dict[str, float]:
    """Solve times per backend [s] and cache-hit time [s] for both default designs (flat floats).

    The structured cvxopt backend solves both models afresh (not from the cache, ≈ 15–20 s
    each) unless ``quick``, which times only the cache hits of the committed designs; with
    ``full`` the dense cvxopt backend is timed as well (≈ 1–2 min per model).
    """
    out: dict[str, float] = {}
    for kind in ModelKind:
        settings = TerminalCostSettings(kind=kind)
        if quick:
            t0 = time.perf_counter()
            hit = solve_terminal_cost(settings=settings, write_cache=False)
            out[f"{kind.value}_cache_hit_s"] = time.perf_counter() - t0
            out[f"{kind.value}_cache_hit"] = float(hit.from_cache is not None)
            continue
        r = solve_terminal_cost(settings=settings, use_cache=False, write_cache=False)
        out[f"{kind.value}_cvxopt_structured_s"] = r.solve_time_s
        out[f"{kind.value}_decrease_margin"] = r.verification.decrease_margin
        with tempfile.TemporaryDirectory() as tmp:
            old = os.environ.get(CACHE_ENV)
            os.environ[CACHE_ENV] = tmp
            try:
                r.key = design_key(TiltrotorParams(), default_weights(), settings)
                save_design(cache_dir() / cache_filename(settings, r.key), r)
                t0 = time.perf_counter()
                hit = solve_terminal_cost(settings=settings)
                out[f"{kind.value}_cache_hit_s"] = time.perf_counter() - t0
                out[f"{kind.value}_cache_hit"] = float(hit.from_cache is not None)
            finally:
                if old is None:
                    os.environ.pop(CACHE_ENV, None)
                else:
                    os.environ[CACHE_ENV] = old
        if full:
            dense = solve_terminal_cost(
                settings=TerminalCostSettings(kind=kind, backend=SdpBackend.CVXOPT_DENSE), use_cache=False, write_cache=False
            )
            out[f"{kind.value}_cvxopt_dense_s"] = dense.solve_time_s
    return out
