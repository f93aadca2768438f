"""``tiltrotor terminal-cost``: solve or load a design and print its checks."""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Sequence
from typing import Any

from tiltrotor_drake.control.linearization import DEFAULT_ACCELERATION_BOX, ModelKind
from tiltrotor_drake.control.terminal_cost.cache import jsonable, solve_terminal_cost
from tiltrotor_drake.control.terminal_cost.problem import SdpBackend, TerminalCostError, TerminalCostSettings
from tiltrotor_drake.control.terminal_cost.verification import Verification
from tiltrotor_drake.errors import ArgumentParser


def _uncertainty(text: str) -> float:
    """argparse type of ``--uncertainty``: a number in [0, 1)."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not 0.0 <= value < 1.0:
        raise argparse.ArgumentTypeError(f"must be a number in [0, 1) (0.3: ±30 %), got {text!r}")
    return value


def robust_summary(verification: Verification) -> dict[str, Any]:
    """The vertex count, the largest decrease eigenvalue (≤ 0 required) and the vertices' margins."""
    return {"vertex_count": verification.vertex_count, "largest_decrease": verification.largest_decrease,
            "margins": verification.margin_summary()}


def cli_main(argv: Sequence[str] | None = None) -> int:
    """``tiltrotor terminal-cost [--model M] [--box AX AY AZ] [--uncertainty U] [--json] [--no-cache] [--backend B]``.

    Prints the solve time, the eigenvalue range of L, the spectral radius of A_i + B_i K at
    each vertex and the worst Lyapunov decrease margin; with ``--uncertainty`` U > 0 the design
    is robust to masses and inertias scaled by 1 ± U (8 acceleration × 8 plant vertices).
    Returns the exit code.
    """
    parser = ArgumentParser(
        prog="tiltrotor terminal-cost",
        description="Solve (or load from the cache) the terminal-cost LMI (3.47) and print the solve time, the "
                    "eigenvalues of L, the closed-loop spectral radii and the Lyapunov decrease margin.")
    parser.add_argument("--model", choices=[k.value for k in ModelKind], default=ModelKind.NONINCREMENTAL.value,
                        help="which error model the terminal cost is for (default: nonincremental)")
    parser.add_argument("--backend", choices=[b.value for b in SdpBackend], default=SdpBackend.CVXOPT.value,
                        help="SDP solver for the LMI (default: cvxopt)")
    parser.add_argument("--box", type=float, nargs=3, metavar=("AX", "AY", "AZ"),
                        help="design for reference accelerations within ±AX, ±AY, ±AZ m/s² (default: ±0.5 each, (4.48))")
    parser.add_argument("--uncertainty", type=_uncertainty, default=0.0, metavar="U",
                        help="design for every plant with masses, inertias and load scaled by 1 ± U independently "
                             "(0.3: the ±30 %% of Section 5.4; default 0: the nominal plant)")
    parser.add_argument("--no-cache", action="store_true", help="solve even if a cached design exists")
    parser.add_argument("--json", action="store_true", help="print a JSON summary")
    parser.add_argument("--verbose", action="store_true", help="print solver progress")
    args = parser.parse_args(list(argv) if argv is not None else None)
    box = DEFAULT_ACCELERATION_BOX if args.box is None else tuple((-abs(h), abs(h)) for h in args.box)
    try:
        settings = TerminalCostSettings(kind=ModelKind(args.model), acceleration_box=box, backend=SdpBackend(args.backend),
                                        uncertainty=args.uncertainty)
    except ValueError as err:
        parser.error(f"--box: {err}")
    t0 = time.perf_counter()
    try:
        result = solve_terminal_cost(settings=settings, use_cache=not args.no_cache, verbose=args.verbose)
    except (TerminalCostError, ImportError) as err:
        print(f"terminal-cost: {err}", file=sys.stderr)
        return 1
    total = time.perf_counter() - t0
    summary = {"model": args.model, "acceleration_box": [list(row) for row in settings.acceleration_box],
               "uncertainty": settings.uncertainty, "wall_time_s": total, **result.summary(),
               **robust_summary(result.verification)}
    if args.json:
        print(json.dumps(jsonable(summary), indent=2))
        return 0
    v = result.verification
    src = f"cache {result.from_cache} (loaded in {result.load_time_s * 1e3:.1f} ms)" if result.from_cache else "solved now"
    bounds = ", ".join(f"±{hi:g}" for _, hi in settings.acceleration_box)
    plant = f", masses and inertias ±{settings.uncertainty:.0%}" if settings.uncertainty > 0 else ""
    print(f"terminal cost, {args.model} model ({result.L.shape[0]} states), accelerations {bounds} m/s²{plant}, {src}")
    solved = (f"solve time {result.solve_time_s:.2f} s when it was designed (loaded now, not solved)" if result.from_cache
              else f"solve time {result.solve_time_s:.2f} s")
    print(f"  solver {result.solver}: {result.status}, {solved}, wall {total:.2f} s")
    print(f"  eig(L) in [{v.L_eigenvalue_range[0]:.4g}, {v.L_eigenvalue_range[1]:.4g}]")
    for i, (rho, d) in enumerate(zip(v.spectral_radii, v.decrease_max_eigenvalues)):
        print(f"  vertex {i}: spectral radius of A_i + B_i K = {rho:.6f}, max eig of decrease = {d:.3g}")
    m = v.margin_summary()
    print(f"  {v.vertex_count} vertices, largest decrease {v.largest_decrease:.3g}; margins min {m['min']:.3g}, "
          f"median {m['median']:.3g}, max {m['max']:.3g}")
    print(f"  worst decrease margin {v.decrease_margin:.3g} (relative to λ_max(L): {v.relative_decrease_margin:.3g})")
    return 0
