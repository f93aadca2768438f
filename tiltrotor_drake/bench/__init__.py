"""Benchmarks behind ``tiltrotor bench``: medians over repeats, reported, never asserted.

Each section is a function returning a flat dict of numbers, in a module of its own
(:mod:`~tiltrotor_drake.bench.plant`, ``multibody``, ``terminal_cost``, ``lqr``, ``mpc``,
``sweep``, ``reproduce``, ``yaml_reader``); :mod:`~tiltrotor_drake.bench.report` formats them beside their
targets and :func:`run_benchmarks` runs the sections by name. They live here, on top of
every layer, so the math and wiring modules carry no benchmark code (and no upward
imports for it).
"""

from __future__ import annotations

import importlib
import sys
import time

from tiltrotor_drake.bench.lqr import bench_controller_update, bench_lqr
from tiltrotor_drake.bench.mpc import (
    CLOSED_LOOP_TARGET_S,
    MPC_STEP_P95_TARGET_US,
    MPC_STEP_RATIO_TARGET,
    bench_mpc,
    closed_loop_shares,
)
from tiltrotor_drake.bench.multibody import bench_multibody
from tiltrotor_drake.bench.plant import bench_plant, python_plant_floor
from tiltrotor_drake.bench.report import format_results, targets
from tiltrotor_drake.bench.reproduce import REPRODUCE_TARGET_S, bench_reproduce
from tiltrotor_drake.bench.sweep import SWEEP_TARGET_CASES_PER_MIN, bench_sweep
from tiltrotor_drake.bench.terminal_cost import bench_terminal_cost
from tiltrotor_drake.bench.timing import machine_reference_ms, time_call
from tiltrotor_drake.bench.yaml_reader import bench_yaml

#: (section name, "module:function") run by ``tiltrotor bench``; each returns a dict.
SECTIONS: tuple[tuple[str, str], ...] = (
    ("plant", "tiltrotor_drake.bench.plant:bench_plant"),
    ("multibody", "tiltrotor_drake.bench.multibody:bench_multibody"),
    ("terminal_cost", "tiltrotor_drake.bench.terminal_cost:bench_terminal_cost"),
    ("lqr", "tiltrotor_drake.bench.lqr:bench_lqr"),
    ("mpc", "tiltrotor_drake.bench.mpc:bench_mpc"),
    ("sweep", "tiltrotor_drake.bench.sweep:bench_sweep"),
    ("reproduce", "tiltrotor_drake.bench.reproduce:bench_reproduce"),
    ("yaml", "tiltrotor_drake.bench.yaml_reader:bench_yaml"),
)


def section_names() -> list[str]:
    """The names ``tiltrotor bench --section`` accepts."""
    return [name for name, _ in SECTIONS]


def run_benchmarks(sections: list[str] | None = None, quick: bool = False, progress: bool = False) -> dict[str, dict]:
    """Run the named sections (all by default); a section that cannot run reports why.

    An unknown section name is a ``ValueError`` listing the known ones. ``progress``
    prints one line per section on stderr as it starts and finishes.
    """
    unknown = [s for s in sections or [] if s not in section_names()]
    if unknown:
        raise ValueError(f"unknown bench section(s) {', '.join(unknown)} (choose from: {', '.join(section_names())})")
    chosen = [(name, target) for name, target in SECTIONS if not sections or name in sections]
    results: dict[str, dict] = {}
    for k, (name, target) in enumerate(chosen, start=1):
        if progress:
            print(f"bench [{k}/{len(chosen)}] {name} ...", file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        results[name] = _run_section(target, quick)
        if progress:
            print(f"bench [{k}/{len(chosen)}] {name} done in {time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)
    return results


def _run_section(target: str, quick: bool) -> dict:
    module_name, func_name = target.split(":")
    try:
        func = getattr(importlib.import_module(module_name), func_name)
    except (ImportError, AttributeError) as err:
        return {"skipped": f"not available: {err}"}
    try:
        return func(quick=quick)
    except TypeError:
        return func()
    except Exception as err:  # a broken section must not hide the others
        return {"error": f"{type(err).__name__}: {err}"}


__all__ = [
    "CLOSED_LOOP_TARGET_S",
    "MPC_STEP_P95_TARGET_US",
    "MPC_STEP_RATIO_TARGET",
    "REPRODUCE_TARGET_S",
    "SECTIONS",
    "SWEEP_TARGET_CASES_PER_MIN",
    "bench_controller_update",
    "bench_lqr",
    "bench_mpc",
    "bench_multibody",
    "bench_plant",
    "bench_reproduce",
    "bench_sweep",
    "bench_terminal_cost",
    "bench_yaml",
    "closed_loop_shares",
    "format_results",
    "machine_reference_ms",
    "python_plant_floor",
    "run_benchmarks",
    "section_names",
    "targets",
    "time_call",
]
