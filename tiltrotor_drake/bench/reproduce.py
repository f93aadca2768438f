"""The reproduce section: the wall time of ``tiltrotor reproduce`` as a user runs it."""

from __future__ import annotations

import pathlib
import re
import statistics
import subprocess
import sys
import tempfile
import time

#: Wall-time target for ``tiltrotor reproduce --jobs 2 --qp-solver daqp`` [s].
REPRODUCE_TARGET_S = 10.0


def bench_reproduce(quick: bool = False, repeats: int | None = None) -> dict[str, float]:
    """Wall time [s] of ``tiltrotor reproduce --jobs 2 --qp-solver daqp`` as a user runs it: a new process, from
    its start to its exit (imports, the 16 runs of 100 s, the 23 figures, the report), median of ``repeats``.

    Also the protocol's own count (``reproduce_protocol_s``: from after its imports to the report) and how many runs
    completed. ``repeats``: 3 (``quick``: 1). ``quick``: 12 runs of 5 s, no diagnostics (no target).
    """
    repeats = repeats if repeats is not None else (1 if quick else 3)
    extra = ["--duration", "5", "--no-diagnostics"] if quick else []
    walls, inner, runs, failed, figures = [], [], 0, 0, 0
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            cmd = [sys.executable, "-m", "tiltrotor_drake.cli", "reproduce", "--jobs", "2", "--qp-solver", "daqp",
                   "--out", tmp, "--no-progress", *extra]
            t0 = time.perf_counter()
            done = subprocess.run(cmd, capture_output=True, text=True)
            walls.append(time.perf_counter() - t0)
            if done.returncode not in (0, 1):
                raise RuntimeError(f"reproduce exited with {done.returncode}: {done.stderr.strip()[-400:]}")
            found = re.search(r"(\d+) runs in ([0-9.]+) s \((\d+) failed\)", done.stdout)
            if found:
                runs, failed = int(found.group(1)), int(found.group(3))
                inner.append(float(found.group(2)))
            figures = len(list(pathlib.Path(tmp, "figures").glob("*.png")))
    out = {"reproduce_wall_s": statistics.median(walls), "reproduce_protocol_s": statistics.median(inner) if inner
           else float("nan"), "reproduce_runs": float(runs), "reproduce_failed": float(failed),
           "reproduce_figures": float(figures), "reproduce_repeats": float(repeats)}
    if not quick:
        out["reproduce_target_s"] = REPRODUCE_TARGET_S
    return out
