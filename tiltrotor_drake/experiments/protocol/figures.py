"""The protocol's figures (in the style of Figures 9–20): planned as plain tasks in the main process, drawn by
the workers from the saved time series as soon as their runs have finished."""

from __future__ import annotations

import concurrent.futures
import pathlib
from typing import Any

import pandas as pd

from tiltrotor_drake.experiments.figure_groups import DEFAULT_GROUPS, figure_columns
from tiltrotor_drake.experiments.protocol.floor import settled_curve
from tiltrotor_drake.experiments.protocol.runs import CASE_LABELS, CASES, RUN_LABELS, RUNS


def figure_tasks(out_dir: pathlib.Path, results: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One plain task per figure (Figures 9–20 style): the four controllers together (nominal) and each
    controller across ±30 % — run labels → saved time series, the group, names and titles."""
    frames = {(r["controller"], r["case"]): r["frame"] for r in results if r.get("frame")}
    fig_dir = str(out_dir / "figures")
    tasks = []
    nominal = {RUN_LABELS[c]: frames[(c, "nominal")] for c in RUNS if (c, "nominal") in frames}
    if nominal:
        for group in (*DEFAULT_GROUPS, "inputs_detail", "path3d"):
            tasks.append({"runs": nominal, "dir": fig_dir, "prefix": "nominal", "title": "Nominal case",
                          "group": group, "settled": True})
    for c in RUNS:
        runs = {CASE_LABELS[k]: frames[(c, k)] for k in CASES if (c, k) in frames}
        if len(runs) > 1:
            for group in ("tracking_errors", "attitude", "rotors_load", "inputs"):
                tasks.append({"runs": runs, "dir": fig_dir, "prefix": f"uncertainty_{c}", "group": group,
                              "title": f"{RUN_LABELS[c]}, ±30 % on masses and inertias", "settled": False})
    return tasks


def ready_figure_tasks(out_dir: pathlib.Path, results: list[dict[str, Any]], expected: set[tuple[str, str]],
                       submitted: set[tuple[str, str]]) -> list[dict[str, Any]]:
    """The tasks of :func:`figure_tasks` not in ``submitted`` (their (prefix, group); updated) whose runs have
    all finished: the nominal figures once every expected nominal run is in ``results``, a controller's ±30 %
    figures once its three cases are."""
    finished = {(r["controller"], r["case"]) for r in results}
    needs = {"nominal": {(c, "nominal") for c in RUNS}} | {f"uncertainty_{c}": {(c, k) for k in CASES} for c in RUNS}
    tasks = []
    for task in figure_tasks(out_dir, results):
        key = (task["prefix"], task["group"])
        if key not in submitted and (needs.get(task["prefix"], set()) & expected) <= finished:
            submitted.add(key)
            tasks.append(task)
    return tasks


def render_figure(task: dict[str, Any]) -> list[str]:
    """Worker: one figure of :func:`figure_tasks` from the saved time series; returns the PNG paths."""
    import pyarrow.parquet as pq

    from tiltrotor_drake.experiments.plotting import save_run_figures  # matplotlib: only where figures are drawn

    wanted = figure_columns(task["group"])  # a fifth of each saved run: a read costs a quarter

    def read(path: str) -> pd.DataFrame:
        return pd.read_parquet(path, columns=[c for c in pq.read_schema(path).names if c in wanted])

    runs = {label: read(path) for label, path in task["runs"].items()}
    settled = settled_curve(next(iter(runs.values()))) if task["settled"] else None
    path3d = task["group"] == "path3d"
    paths = save_run_figures(runs, task["dir"], prefix=task["prefix"], title=task["title"], settled=settled,
                             groups=() if path3d else (task["group"],), path3d=path3d)
    return [str(p) for p in paths]


def write_figures(out_dir: pathlib.Path, results: list[dict[str, Any]],
                  pool: concurrent.futures.Executor | None = None) -> list[str]:
    """Write every figure of :func:`figure_tasks`, on ``pool``'s workers when given (they run in parallel)."""
    tasks = figure_tasks(out_dir, results)
    done = pool.map(render_figure, tasks) if pool is not None else map(render_figure, tasks)
    return [p for paths in done for p in paths]


class FigureQueue:
    """Queues each figure on ``pool`` as soon as its runs are done, so that the workers draw while the last
    runs finish; without a pool (or with ``enabled`` false) it queues nothing."""

    def __init__(self, out_dir: pathlib.Path, pool: concurrent.futures.Executor | None, enabled: bool = True,
                 expected: set[tuple[str, str]] | None = None):
        self.out_dir, self.pool, self.enabled = out_dir, pool, enabled
        self.expected = expected if expected is not None else {(c, k) for k in CASES for c in RUNS}
        self.futures: list[concurrent.futures.Future] = []
        self.submitted: set[tuple[str, str]] = set()
        self.arrived: list[dict[str, Any]] = []

    def on_result(self, result: dict[str, Any]) -> None:
        """A run has finished: queue the figures it completes."""
        self.arrived.append(result)
        if self.pool is not None and self.enabled:
            self._submit(ready_figure_tasks(self.out_dir, self.arrived, self.expected, self.submitted))

    def finish(self, results: list[dict[str, Any]]) -> None:
        """Every run has finished: queue the figures not queued yet (draw them here without a pool)."""
        if not self.enabled:
            return
        if self.pool is not None:
            self._submit(ready_figure_tasks(self.out_dir, results, set(), self.submitted))
        else:
            write_figures(self.out_dir, results)

    def wait(self) -> None:
        """Wait for the queued figures (raises what a worker raised)."""
        for future in self.futures:
            future.result()

    def _submit(self, tasks: list[dict[str, Any]]) -> None:
        self.futures.extend(self.pool.submit(render_figure, t) for t in tasks)
