"""The YAML section: the scenario reader's event route against PyYAML's C loader on the same text."""

from __future__ import annotations

import time

import yaml

from tiltrotor_drake.experiments.schema import parse_yaml


def bench_yaml(quick: bool = False, rows: int = 20_000, repeat: int = 3) -> dict[str, float]:
    """CPU time [ms] (best of ``repeat``) to read ``rows`` lines of ``- [x, y, 1.5]`` (a long scenario
    table) with :func:`~tiltrotor_drake.experiments.schema.parse_yaml` and with ``yaml.CSafeLoader``,
    and their ratio (the reader exists for speed: below 1 is its target). ``quick``: 2,000 rows.
    Without libyaml the section says so."""
    if not hasattr(yaml, "CSafeLoader"):
        return {"skipped": "PyYAML without libyaml"}
    rows = min(rows, 2_000) if quick else rows
    text = "".join(f"- [{i * 0.001:.6f}, {i * 0.002:.6f}, 1.5]\n" for i in range(rows))

    def cpu_ms(fn) -> float:
        best = float("inf")
        for _ in range(repeat):
            t0 = time.process_time()
            fn()
            best = min(best, time.process_time() - t0)
        return best * 1e3

    ours = cpu_ms(lambda: parse_yaml(text))
    theirs = cpu_ms(lambda: yaml.load(text, Loader=yaml.CSafeLoader))
    return {"yaml_rows": float(rows), "parse_yaml_ms": ours, "csafeloader_ms": theirs,
            "parse_yaml_ratio_to_csafeloader": ours / theirs if theirs > 0 else float("nan")}
