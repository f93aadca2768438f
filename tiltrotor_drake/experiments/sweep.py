"""Monte-Carlo robustness sweeps on Dask: thousands of cases, one machine or a cluster.

A sweep specification (YAML, loaded strictly like scenarios) names a base scenario,
the controllers to compare, the distributions of the uncertain quantities, the
number of samples and the seed. Each sample draws one set of values (from
``numpy.random.default_rng([seed, sample])``, so the same seed gives the same cases on
any number of workers) and is run once per controller (paired comparison).

Workers receive plain case dictionaries and build their own Diagram (pydrake objects
do not pickle). Each finished case is written at once as one row to
``DIR/cases/<case_id>.parquet`` (a Parquet dataset), so an interrupted sweep resumes
and skips finished cases; a failed or diverged case is a row with its status and
reason. ``DIR/results.parquet`` and ``DIR/summary.md`` are written at the end.

A sweep folder belongs to one specification: ``DIR/sweep.json`` records the
fingerprint of the resolved specification (:func:`spec_fingerprint`: every field and
the base scenario after overrides) and the package version, and every case id starts
with that fingerprint. A rerun into the same folder resumes only if both match;
otherwise it is refused with a one-line error before anything runs, unless
``overwrite`` (``--overwrite``), which deletes the folder and starts clean.
"""

import copy
import dataclasses
import hashlib
import json
import logging
import pathlib
import sys
import time
import typing
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
import yaml
from threadpoolctl import threadpool_limits

from tiltrotor_drake.errors import ArgumentParser, ConfigError, UsageError, positive_int
from tiltrotor_drake.experiments.outputs import claim_job_dir
from tiltrotor_drake.experiments.scenarios import (
    ControllerKind,
    apply_overrides,
    chapter5_scenario,
    scenario_from_dict,
)
from tiltrotor_drake.experiments.scenarios.names import MAX_SPEC_NAME_CHARS, name_rule
from tiltrotor_drake.experiments.schema import (
    NONNEGATIVE,
    POSITIVE,
    Rule,
    between,
    build,
    check_rules,
    check_types,
    load_yaml_file,
    one_of,
    rules,
    vector,
)
from tiltrotor_drake.experiments.simulate import run_scenario
from tiltrotor_drake.model.kernel import float_kernel


@rules(kind=one_of(("uniform", "normal")), std=NONNEGATIVE, size=between(1, 10_000))
@dataclass
class Distribution:
    """One uncertain quantity.

    ``path`` is a dotted scenario path, with ``[i]`` for list items
    (``uncertainty.mass_scale``, ``initial.load_offset``, ``disturbances.steps[2].value``).
    ``kind``: ``uniform`` (``low``, ``high``) or ``normal`` (``mean``, ``std``); ``size`` > 1
    draws a list (e.g. 2 load-angle offsets).
    """

    path: str = ""
    kind: str = "uniform"
    low: float = 0.0
    high: float = 1.0
    mean: float = 0.0
    std: float = 1.0
    size: int = 1


@rules(name=name_rule(MAX_SPEC_NAME_CHARS), controllers=vector(item=one_of(ControllerKind), min_length=1),
       samples=between(1, 10_000_000),
       seed=between(0, 2**40), duration=POSITIVE,
       wall_time_limit=Rule(low=0.0, low_open=True, allow_inf=True, note=".inf: no limit"))
@dataclass
class SweepSpec:
    """A Monte-Carlo sweep: base scenario (file or inline), controllers, distributions, samples, seed."""

    name: str = "sweep"
    base: str | None = None
    base_scenario: dict[str, typing.Any] | None = None
    controllers: list[str] = field(default_factory=lambda: ["lqr"])
    samples: int = 10
    seed: int = 0
    duration: float | None = None
    overrides: list[str] = field(default_factory=list)
    distributions: list[Distribution] = field(default_factory=list)
    wall_time_limit: float = 600.0

    def validate(self) -> "SweepSpec":
        """Check every field (rules on the classes), then the fields that depend on each other."""
        check_rules(self)
        for i, d in enumerate(self.distributions):
            where = f"distributions[{i}]"
            if not d.path:
                raise ConfigError(f"{where}.path: required")
            if d.kind == "uniform" and not d.low <= d.high:
                raise ConfigError(f"{where}.high: must be >= low ({d.low}), got {d.high}")
        return self


# ----------------------------------------------------------------------------- spec → cases
def load_sweep_spec(path: str | pathlib.Path) -> tuple[SweepSpec, dict[str, Any]]:
    """Load and validate a sweep YAML; return the spec and the base scenario dict. Fails before any case runs."""
    path = pathlib.Path(path)
    data = load_yaml_file(path, "sweep specification")
    try:
        return spec_from_dict(data, base_dir=path.parent)
    except ConfigError as err:
        raise ConfigError(f"{path.name}: {err}") from None


def spec_from_dict(data: dict[str, Any], base_dir: pathlib.Path | None = None) -> tuple[SweepSpec, dict[str, Any]]:
    """Validate a sweep dict strictly; build every case's scenario once to catch bad paths early."""
    if not isinstance(data, dict):
        raise ConfigError("a sweep specification must be a mapping")
    check_types(SweepSpec, data, "")
    spec = build(SweepSpec, data).validate()
    if spec.base and spec.base_scenario:
        raise ConfigError("base / base_scenario: give one, not both")
    if spec.base:
        base_path = pathlib.Path(spec.base)
        if not base_path.is_absolute() and base_dir is not None and not base_path.exists():
            base_path = base_dir / base_path
        base = load_yaml_file(base_path, "base scenario")
    elif spec.base_scenario is not None:
        base = dict(spec.base_scenario)
    else:
        base = chapter5_scenario().to_dict()
    base = apply_overrides(base, spec.overrides)
    if spec.duration is not None:
        base["duration"] = spec.duration
    try:
        scenario_from_dict(base)
    except ConfigError as err:
        raise ConfigError(f"base scenario: {err}") from None
    # Check every distribution path against a sample case before anything runs.
    try:
        probe = make_cases(spec, base, limit=1)
        for case in probe:
            scenario_from_dict(case["scenario"])
    except (ConfigError, ValueError, TypeError, AttributeError, KeyError, IndexError) as err:
        raise ConfigError(f"distributions: {' '.join(str(err).split())}") from None
    return spec, base


def spec_fingerprint(spec: SweepSpec, base: dict[str, Any]) -> str:
    """SHA-256 (hex) of everything that determines a sweep's cases: every field of ``spec`` and the resolved base scenario.

    The base scenario enters by content (after overrides and duration), not by file name.
    """
    fields = {k: v for k, v in dataclasses.asdict(spec).items() if k not in ("base", "base_scenario")}
    payload = json.dumps({"spec": fields, "base": base}, sort_keys=True, default=repr)
    return hashlib.sha256(payload.encode()).hexdigest()


#: The file that records which specification (and package version) a sweep folder belongs to.
SWEEP_MANIFEST = "sweep.json"
#: Hex digits of the fingerprint at the start of every case id.
CASE_ID_DIGITS = 10


def _package_version() -> str:
    from importlib.metadata import PackageNotFoundError, version  # stdlib; only for the manifest

    try:
        return version("tiltrotor_drake")
    except PackageNotFoundError:
        return "unknown"


def prepare_sweep_dir(out_dir: str | pathlib.Path, spec: SweepSpec, base: dict[str, Any],
                      overwrite: bool = False) -> pathlib.Path:
    """Make ``out_dir`` the folder of this sweep, or refuse in one line before anything runs.

    A new or empty folder gets :data:`SWEEP_MANIFEST`; a folder of the same specification
    and package version is resumed; anything else (another specification, another version,
    a non-empty folder that is not a sweep) raises :class:`~tiltrotor_drake.errors.ConfigError`
    unless ``overwrite``, which deletes the folder first.
    """
    manifest = {"fingerprint": spec_fingerprint(spec, base), "version": _package_version(), "name": spec.name,
                "cases": spec.samples * len(spec.controllers)}

    def refusal(old):
        if old is None:
            return "is not empty and holds no sweep"
        if old.get("fingerprint") != manifest["fingerprint"]:
            return (f"holds sweep {old.get('name')!r} of another specification "
                    f"({str(old.get('fingerprint'))[:CASE_ID_DIGITS]}, this one is {manifest['fingerprint'][:CASE_ID_DIGITS]})")
        return f"was made by tiltrotor_drake {old.get('version')}, this is {manifest['version']}"

    return claim_job_dir(out_dir, SWEEP_MANIFEST, manifest, refusal, overwrite, subdirs=(CASES_DIR,))


def _path_tokens(path: str) -> list[Any]:
    """The keys (str) and list indices (int) of a dotted scenario path such as ``disturbances.steps[2].value``."""
    tokens: list[Any] = []
    for part in path.split("."):
        while "[" in part:
            name, rest = part.split("[", 1)
            if name:
                tokens.append(name)
            if "]" not in rest or not rest.split("]", 1)[0].isdigit():
                raise ConfigError(f"{path}: expected name[index] with a whole-number index")
            index, part = rest.split("]", 1)
            tokens.append(int(index))
        if part:
            tokens.append(part)
    if not tokens:
        raise ConfigError(f"{path!r}: empty path")
    return tokens


def _check_index(node: Any, index: int, path: str) -> None:
    if not isinstance(node, list) or index >= len(node):
        raise ValueError(f"{path}: index [{index}] out of range")


def _set_path(data: dict[str, Any], path: str, value: Any) -> None:
    """Set ``value`` at the dotted ``path`` of ``data``; missing mappings and lists on the way are created."""
    tokens = _path_tokens(path)
    node: Any = data
    for tok, nxt in zip(tokens[:-1], tokens[1:]):
        if isinstance(tok, int):
            _check_index(node, tok, path)
        elif node.get(tok) is None:
            node[tok] = [] if isinstance(nxt, int) else {}
        node = node[tok]
    last = tokens[-1]
    if isinstance(last, int):
        _check_index(node, last, path)
    node[last] = value


def sample_values(spec: SweepSpec, sample: int) -> dict[str, Any]:
    """The values drawn for one sample (independent of workers and of other samples)."""
    rng = np.random.default_rng([spec.seed, sample])
    values: dict[str, Any] = {}
    for d in spec.distributions:
        if d.kind == "uniform":
            draw = rng.uniform(d.low, d.high, d.size)
        else:
            draw = rng.normal(d.mean, d.std, d.size)
        values[d.path] = float(draw[0]) if d.size == 1 else [float(v) for v in draw]
    return values


def make_cases(spec: SweepSpec, base: dict[str, Any], limit: int | None = None) -> list[dict[str, Any]]:
    """Plain case dicts: ``case_id``, ``sample``, ``controller``, ``values`` and the full ``scenario`` dict."""
    cases = []
    prefix = spec_fingerprint(spec, base)[:CASE_ID_DIGITS]
    for sample in range(spec.samples if limit is None else min(limit, spec.samples)):
        values = sample_values(spec, sample)
        for controller in spec.controllers:
            scenario = copy.deepcopy(base)
            scenario.setdefault("controller", {})["kind"] = controller
            scenario["seed"] = int(spec.seed * 100003 + sample)
            for path, value in values.items():
                _set_path(scenario, path, value)
            case_id = f"{prefix}_{sample:05d}_{controller}"
            scenario["name"] = f"{spec.name}_{case_id}"
            cases.append({"case_id": case_id, "sample": sample, "controller": controller, "values": values,
                          "scenario": scenario, "wall_time_limit": spec.wall_time_limit})
    return cases


# ----------------------------------------------------------------------------- one case (runs on a worker)
def _input_columns(values: dict[str, Any]) -> dict[str, Any]:
    """The drawn values as row columns: ``in:<path>``, or ``in:<path>[i]`` per item of a list."""
    row: dict[str, Any] = {}
    for path, value in values.items():
        if isinstance(value, list):
            for i, v in enumerate(value):
                row[f"in:{path}[{i}]"] = v
        else:
            row[f"in:{path}"] = value
    return row


def run_case(case: dict[str, Any]) -> dict[str, Any]:
    """Run one case from its plain dict; never raises: failures become a row with status and reason."""
    row: dict[str, Any] = {"case_id": case["case_id"], "sample": case["sample"], "controller": case["controller"]}
    row.update(_input_columns(case["values"]))
    t0 = time.perf_counter()
    try:
        scenario = scenario_from_dict(case["scenario"])
        results = run_scenario(scenario, wall_time_limit=case.get("wall_time_limit"))
        row.update({"status": results.status, "reason": results.reason})
        row.update({f"m:{k}": v for k, v in results.metrics.items()})
        row["simulated_s"] = results.simulated_time
    except Exception as err:  # a broken case must not stop the sweep
        row.update({"status": "failed", "reason": f"{type(err).__name__}: {err}"})
    row["wall_time_s"] = time.perf_counter() - t0
    return row


# ----------------------------------------------------------------------------- execution
#: Simulated seconds of the warm-up runs of :func:`_warm_worker` (a few controller samples).
WARM_UP_DURATION = 0.05


def _warm_worker(scenarios: list[dict[str, Any]] | None = None) -> int:
    """Import the toolkit, load its compiled kernels and pin BLAS to one thread on a worker.

    Workers are single-threaded processes: a multi-threaded BLAS in each of them would
    oversubscribe the cores (measured: 77 % parallel efficiency on 2 cores without the pin).
    ``scenarios`` (one per controller of the sweep) are run for :data:`WARM_UP_DURATION`
    so that the controllers' kernels (the fused QP, the controller sample, the reference
    grid) and the nominal design are loaded before the first case, not inside it; a
    warm-up that fails is skipped (the case itself will report why). Returns how many
    warm-up runs completed.
    """
    threadpool_limits(limits=1)
    float_kernel()  # compiles (with a one-line message) only when numba has no cache yet
    done = 0
    for data in scenarios or []:
        try:
            run_scenario(scenario_from_dict({**data, "duration": WARM_UP_DURATION}))
            done += 1
        except Exception:  # noqa: BLE001 — a warm-up only: the case reports its own failure
            pass
    return done


#: The folder of a sweep's finished cases (one parquet frame and one scenario YAML per case).
CASES_DIR = "cases"


def _cases_dir(out_dir: pathlib.Path) -> pathlib.Path:
    return out_dir / CASES_DIR


def finished_case_ids(out_dir: pathlib.Path) -> set[str]:
    """Case ids already written in ``out_dir`` (for resuming)."""
    return {p.stem for p in _cases_dir(out_dir).glob("*.parquet")}


def _write_row(out_dir: pathlib.Path, row: dict[str, Any]) -> None:
    path = _cases_dir(out_dir) / f"{row['case_id']}.parquet"
    tmp = path.with_suffix(".tmp")
    pd.DataFrame([row]).to_parquet(tmp, index=False)
    tmp.replace(path)  # atomic: a killed sweep never leaves a half-written row


def collect_results(out_dir: pathlib.Path) -> pd.DataFrame:
    """All finished rows, sorted by case id."""
    files = sorted(_cases_dir(out_dir).glob("*.parquet"))
    if not files:
        return pd.DataFrame()
    return pd.concat([pd.read_parquet(f) for f in files], ignore_index=True).sort_values("case_id", ignore_index=True)


def run_sweep(
    spec: SweepSpec,
    base: dict[str, Any],
    out_dir: str | pathlib.Path,
    workers: int = 1,
    scheduler: str | None = None,
    progress: bool = True,
    max_cases: int | None = None,
    overwrite: bool = False,
) -> pd.DataFrame:
    """Run every case not yet in ``out_dir`` on Dask; return all rows (finished before and now).

    ``scheduler`` connects to an existing Dask cluster; otherwise a ``LocalCluster`` of
    ``workers`` (>= 1) single-threaded processes is started on localhost. ``max_cases``
    stops after that many new cases (used to test resuming). ``out_dir`` must be new,
    empty or a folder of this same specification (:func:`prepare_sweep_dir`; ``overwrite``
    deletes it first).
    """
    if scheduler is None and not (isinstance(workers, int) and workers >= 1):
        raise UsageError(f"--workers: must be >= 1, got {workers}")
    out_dir = prepare_sweep_dir(out_dir, spec, base, overwrite=overwrite)
    frame = run_cases(make_cases(spec, base), out_dir, spec.name, workers, scheduler, progress, max_cases)
    if len(frame):
        write_summary(frame, pathlib.Path(out_dir), spec)
    return frame


def run_cases(
    cases: list[dict[str, Any]],
    out_dir: str | pathlib.Path,
    name: str = "sweep",
    workers: int = 1,
    scheduler: str | None = None,
    progress: bool = True,
    max_cases: int | None = None,
) -> pd.DataFrame:
    """Run plain case dicts (the format of :func:`make_cases`) not yet in ``out_dir`` on Dask.

    The execution half of :func:`run_sweep` (resumable rows in ``out_dir/cases``,
    ``out_dir/results.parquet``), for any list of cases — a Monte-Carlo sample or a fixed grid.
    """
    if scheduler is None and not (isinstance(workers, int) and workers >= 1):
        raise UsageError(f"--workers: must be >= 1, got {workers}")
    out_dir = pathlib.Path(out_dir)
    _cases_dir(out_dir).mkdir(parents=True, exist_ok=True)
    _write_case_scenarios(cases, out_dir)
    done = finished_case_ids(out_dir)
    todo = [c for c in cases if c["case_id"] not in done]
    if max_cases is not None:
        todo = todo[:max_cases]
    timing: dict[str, float] = {}
    if todo:
        timing = _run_on_dask(todo, out_dir, name, workers, scheduler, progress)
    frame = collect_results(out_dir)
    if len(frame):
        frame.to_parquet(out_dir / "results.parquet", index=False)
    frame.attrs["timing"] = timing  # cluster start-up, worker warm-up, computing the new cases [s]
    return frame


def _write_case_scenarios(cases: list[dict[str, Any]], out_dir: pathlib.Path) -> None:
    """``cases/<case_id>.yaml``: each case's scenario, which ``tiltrotor run`` re-runs alone."""
    for case in cases:
        path = _cases_dir(out_dir) / f"{case['case_id']}.yaml"
        if not path.exists():
            path.write_text(yaml.safe_dump(case["scenario"], sort_keys=False))


def _connect(workers: int, scheduler: str | None):
    """A Dask client of the cluster at ``scheduler``, or of a new LocalCluster of ``workers``; and that cluster."""
    from dask.distributed import Client, LocalCluster  # heavy: only when a sweep runs

    if scheduler:
        try:
            return Client(scheduler, timeout="10s"), None
        except (OSError, TimeoutError, ValueError) as err:
            raise UsageError(f"--scheduler {scheduler}: cannot connect ({' '.join(str(err).split())[:160]})") from None
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           dashboard_address=None, host="127.0.0.1", silence_logs=logging.WARNING)
    return Client(cluster), cluster


def _run_on_dask(todo: list[dict[str, Any]], out_dir: pathlib.Path, name: str, workers: int,
                 scheduler: str | None, progress: bool) -> dict[str, float]:
    """Run ``todo`` on Dask, writing each row as it finishes; return the phases' wall times [s]."""
    t_start = time.perf_counter()
    client, cluster = _connect(workers, scheduler)
    t_ready = time.perf_counter()
    try:
        warm = {c["controller"]: c["scenario"] for c in todo}  # one short run per controller
        client.run(_warm_worker, list(warm.values()))
        t_warm = time.perf_counter()
        _compute(client, todo, out_dir, name, progress)
        return {"startup_s": t_warm - t_start, "warm_up_s": t_warm - t_ready, "compute_s": time.perf_counter() - t_warm}
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _compute(client, todo: list[dict[str, Any]], out_dir: pathlib.Path, name: str, progress: bool) -> None:
    """Submit every case of ``todo`` and write its row as it completes (a worker's death is a failed row)."""
    from dask.distributed import as_completed  # heavy: only when a sweep runs

    bar = None
    if progress:
        from tqdm import tqdm  # progress bar only

        bar = tqdm(total=len(todo), desc=name, unit="case", file=sys.stderr)
    futures = {client.submit(run_case, case, pure=False): case for case in todo}
    for future in as_completed(list(futures)):
        try:
            row = future.result()
        except Exception as err:  # a worker died: record it, go on
            case = futures[future]
            row = {"case_id": case["case_id"], "sample": case["sample"], "controller": case["controller"],
                   "status": "failed", "reason": f"worker error: {type(err).__name__}: {err}"}
        _write_row(out_dir, row)
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()


# ----------------------------------------------------------------------------- report
def write_summary(frame: pd.DataFrame, out_dir: pathlib.Path, spec: SweepSpec, worst: int = 5) -> pathlib.Path:
    """summary.md: success rate per controller, MSE distributions (box plots), worst cases and their commands."""
    lines = [f"# Sweep `{spec.name}`", "", f"{len(frame)} cases, seed {spec.seed}.", ""]
    frame = frame.copy()
    if "m:mse_x" in frame:
        frame["position_mse"] = frame[["m:mse_x", "m:mse_y", "m:mse_z"]].sum(axis=1)
        frame["load_mse"] = frame[["m:mse_gamma_1", "m:mse_gamma_2"]].sum(axis=1)
    lines += _controller_table(frame)
    if "position_mse" in frame:
        lines += _boxplots(frame, out_dir)
    lines += _failed_cases(frame, out_dir)
    if "position_mse" in frame:
        lines += _worst_cases(frame, out_dir, worst)
    path = out_dir / "summary.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def _controller_table(frame: pd.DataFrame) -> list[str]:
    """The summary's table: cases, successes and median MSEs per controller."""
    lines = ["| controller | cases | ok | success rate | median position MSE [m²] | median load MSE [rad²] |", "|---|---|---|---|---|---|"]
    for controller, group in frame.groupby("controller"):
        ok = group[group["status"] == "ok"]
        pos = f"{ok['position_mse'].median():.3g}" if "position_mse" in ok and len(ok) else "–"
        load = f"{ok['load_mse'].median():.3g}" if "load_mse" in ok and len(ok) else "–"
        lines.append(f"| {controller} | {len(group)} | {len(ok)} | {len(ok) / len(group):.0%} | {pos} | {load} |")
    return lines


def _boxplots(frame: pd.DataFrame, out_dir: pathlib.Path) -> list[str]:
    """``mse_boxplots.png`` of the successful cases per controller, and the summary's line showing it."""
    from matplotlib.figure import Figure  # heavy, and only needed for the summary figure

    ok = frame[frame["status"] == "ok"]
    if not len(ok):
        return []
    fig = Figure(figsize=(9, 3.5))
    axes = fig.subplots(1, 2)
    for ax, col, label in ((axes[0], "position_mse", "position MSE [m²]"), (axes[1], "load_mse", "load MSE [rad²]")):
        groups = [(c, g[col].dropna().to_numpy()) for c, g in ok.groupby("controller")]
        ax.boxplot([g for _, g in groups], tick_labels=[c for c, _ in groups])
        ax.set_yscale("log")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(out_dir / "mse_boxplots.png", dpi=110)
    return ["", "![MSE distributions](mse_boxplots.png)"]


def _failed_cases(frame: pd.DataFrame, out_dir: pathlib.Path) -> list[str]:
    """The summary's table of failed or diverged cases (the first 20) and the commands that re-run them."""
    failed = frame[frame["status"] != "ok"]
    if not len(failed):
        return []
    lines = ["", "## Failed or diverged cases", "", "| case | status | reason | re-run |", "|---|---|---|---|"]
    for _, r in failed.head(20).iterrows():
        lines.append(f"| {r['case_id']} | {r['status']} | {str(r['reason'])[:120]} | `tiltrotor run {out_dir / 'cases' / (r['case_id'] + '.yaml')}` |")
    return lines


def _worst_cases(frame: pd.DataFrame, out_dir: pathlib.Path, worst: int) -> list[str]:
    """The summary's table of the ``worst`` successful cases by position MSE and the commands that re-run them."""
    ranked = frame[frame["status"] == "ok"].sort_values("position_mse", ascending=False).head(worst)
    lines = ["", "## Worst cases (position MSE)", "", "| case | position MSE [m²] | load MSE [rad²] | re-run |", "|---|---|---|---|"]
    for _, r in ranked.iterrows():
        lines.append(f"| {r['case_id']} | {r['position_mse']:.3g} | {r['load_mse']:.3g} | `tiltrotor run {out_dir / 'cases' / (r['case_id'] + '.yaml')}` |")
    return lines


def cli_main(argv: list[str] | None = None) -> int:
    """``tiltrotor sweep SPEC.yaml --out DIR [--workers N] [--scheduler ADDRESS] [--overwrite]``.

    The specification, ``--out`` and ``--workers`` are checked before any case runs; a
    bad one raises a one-line :class:`~tiltrotor_drake.errors.ConfigError`.
    """
    parser = ArgumentParser(prog="tiltrotor sweep", description="Monte-Carlo sweep on Dask")
    parser.add_argument("spec", help="sweep specification YAML")
    parser.add_argument("--out", required=True,
                        help="output directory (resumes if it holds finished cases of this same specification)")
    parser.add_argument("--workers", type=positive_int, default=2, help="LocalCluster worker processes (default 2)")
    parser.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler (tcp://host:8786)")
    parser.add_argument("--overwrite", action="store_true",
                        help="delete --out first if it holds another specification's sweep (start clean)")
    parser.add_argument("--no-progress", action="store_true", help="do not show the progress bar")
    args = parser.parse_args(argv)
    spec, base = load_sweep_spec(args.spec)
    t0 = time.perf_counter()
    frame = run_sweep(spec, base, args.out, workers=args.workers, scheduler=args.scheduler,
                      progress=not args.no_progress, overwrite=args.overwrite)
    wall = time.perf_counter() - t0
    ok = int((frame["status"] == "ok").sum()) if len(frame) else 0
    print(f"{len(frame)} cases ({ok} ok) in {wall:.1f} s; results in {pathlib.Path(args.out) / 'results.parquet'}")
    return 0
