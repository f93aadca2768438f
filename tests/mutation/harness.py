"""A small mutation check of the layers between the math (the wiring from a scenario to the numbers).

Each curated mutation in ``mutations.yaml`` names a module, a function in it (by qualname), a snippet of
that function (a Python expression or statements, matched by AST: see :mod:`tests.mutation.locate`), its
replacement and the pytest node ids that must kill it. For each one the harness edits a *temporary copy*
of the package (the working tree is never touched), runs those tests there with ``PYTHONPATH`` pointing at
the copy, and records whether a test failed (killed) or all passed (survived). Reformatting the code or
moving the function within its module or to another module of the package keeps an entry valid; a snippet
the function no longer has exactly once, or a function no module defines, is reported as ``missing``, so a
refactor that rewrites the code makes the check fail loudly instead of silently testing nothing.

Before any mutation the same tests run on the unmutated copy (the baseline): a test that
already fails there cannot kill anything.

``python -m tests.mutation.harness [--only ID ...] [--jobs N] [--no-baseline] [--list]`` prints the
table (mutation → killing test) and exits non-zero unless every mutation was killed; ``--list`` prints
where each entry applies and runs nothing.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import contextlib
import dataclasses
import importlib.util
import json
import os
import pathlib
import re
import select
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import yaml

from tests.mutation.locate import Edit, LocateError, Resolution, mutated_texts, resolve

ROOT = pathlib.Path(__file__).resolve().parents[2]
MUTATIONS_YAML = pathlib.Path(__file__).with_name("mutations.yaml")
#: What is copied next to the package: the tests (they import it), the scenario YAMLs
#: they load, and pyproject.toml (pytest's markers and options).
COPIED = ("tiltrotor_drake", "tests", "diagrams", "pyproject.toml")
TIMEOUT_S = 240.0
#: Third-party modules a fork server imports once, so that each test run only imports tiltrotor_drake
#: (from the copy, fresh: the server never imports it) and the tests; importing these is most of a
#: short pytest run's time.
PRELOAD = ("numpy", "scipy.linalg", "scipy.sparse", "scipy.optimize", "pandas", "pyarrow.parquet", "yaml", "numba",
           "matplotlib.pyplot", "pytest", "pydrake.systems.framework", "pydrake.systems.analysis",
           "pydrake.systems.primitives", "pydrake.systems.scalar_conversion", "pydrake.multibody.plant",
           "pydrake.multibody.tree", "pydrake.geometry", "pydrake.math", "pydrake.solvers", "pydrake.common.yaml",
           "pydrake.autodiffutils")
_SERVER = r"""
import importlib, json, os, sys
for name in sys.argv[1:]:
    try:
        importlib.import_module(name)
    except Exception:
        pass
assert not any(m == "tiltrotor_drake" or m.startswith(("tiltrotor_drake.", "tests")) for m in sys.modules)
print("ready", flush=True)
for line in sys.stdin:
    request = json.loads(line)
    pid = os.fork()
    if pid == 0:
        fd = os.open(request["log"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        os.dup2(fd, 1)
        os.dup2(fd, 2)
        os.environ.update(request["env"])
        import pytest
        code = pytest.main(request["args"])
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(int(code))
    print(json.dumps({"pid": pid}), flush=True)
    _, status = os.waitpid(pid, 0)
    print(json.dumps({"rc": os.waitstatus_to_exitcode(status)}), flush=True)
"""


@dataclasses.dataclass(frozen=True)
class Mutation:
    """One curated mutation: its ``edits`` (one, or a few applied together); ``tests`` must fail."""

    id: str
    edits: tuple[Edit, ...]
    tests: tuple[str, ...]
    why: str = ""

    @classmethod
    def single(cls, id: str, module: str, function: str | None, original: str, replacement: str,
               tests: tuple[str, ...], why: str = "") -> Mutation:
        return cls(id, (Edit(module, function, original, replacement),), tuple(tests), why)

    @property
    def where(self) -> str:
        """``module:function`` of each edit (as named in the YAML)."""
        return ", ".join(dict.fromkeys(f"{e.module}:{e.scope}" for e in self.edits))

    def resolve(self, root: pathlib.Path) -> list[Resolution]:
        """Where each edit applies in the tree at ``root``; a :class:`LocateError` naming the entry otherwise."""
        return [resolve(root, self.id, e) for e in self.edits]


@dataclasses.dataclass
class Outcome:
    """``status``: killed, survived, missing (entry not found once), error (collection/usage) or timeout."""

    mutation: Mutation
    status: str
    killer: str = ""
    seconds: float = 0.0
    detail: str = ""


_ENTRY_KEYS = {"id", "module", "function", "original", "replacement", "edits", "tests", "why"}
_EDIT_KEYS = {"module", "function", "original", "replacement"}


def _edit(where: str, entry: dict, defaults: dict) -> Edit:
    merged = defaults | entry
    missing = [k for k in ("module", "original", "replacement") if not isinstance(merged.get(k), str)]
    if missing:
        raise ValueError(f"{where}: missing {', '.join(missing)} (strings)")
    if merged["original"] == merged["replacement"]:
        raise ValueError(f"{where}: replacement equals original")
    return Edit(merged["module"], merged.get("function") or None, merged["original"], merged["replacement"])


def _edits(where: str, entry: dict) -> tuple[Edit, ...]:
    """The entry's one edit (function/original/replacement) or its list of ``edits``."""
    if "edits" not in entry:
        return (_edit(where, entry, {}),)
    if {"function", "original", "replacement"} & set(entry) or not entry["edits"]:
        raise ValueError(f"{where}: give either edits (a non-empty list) or function/original/replacement")
    for j, e in enumerate(entry["edits"]):
        if not isinstance(e, dict) or set(e) - _EDIT_KEYS:
            raise ValueError(f"{where}.edits[{j}]: keys are {sorted(_EDIT_KEYS)}")
    return tuple(_edit(f"{where}.edits[{j}]", e, {"module": entry["module"]}) for j, e in enumerate(entry["edits"]))


def load_mutations(path: pathlib.Path = MUTATIONS_YAML) -> list[Mutation]:
    """The mutations of ``path``; a malformed entry is a ValueError naming it."""
    data = yaml.safe_load(path.read_text()) or []
    out, seen = [], set()
    for i, entry in enumerate(data):
        where = f"{path.name}[{i}]"
        missing = [k for k in ("id", "module", "tests") if k not in entry]
        if missing:
            raise ValueError(f"{where}: missing {', '.join(missing)}")
        where = f"{where} ({entry['id']})"
        unknown = set(entry) - _ENTRY_KEYS
        if unknown:
            raise ValueError(f"{where}: unknown keys {sorted(unknown)}")
        if entry["id"] in seen:
            raise ValueError(f"{where}.id: duplicate {entry['id']!r}")
        tests = entry["tests"]
        if isinstance(tests, str) or not tests:
            raise ValueError(f"{where}.tests: give a non-empty list of pytest node ids")
        seen.add(entry["id"])
        out.append(Mutation(entry["id"], _edits(where, entry), tuple(tests), entry.get("why", "")))
    return out


def resolution_problems(root: pathlib.Path, mutations: list[Mutation]) -> dict[str, str]:
    """Mutation id → why it cannot be applied to ``root`` (function not found once, snippet not matched once, …)."""
    problems = {}
    for m in mutations:
        try:
            m.resolve(root)
        except LocateError as err:
            problems[m.id] = str(err)
    return problems


def test_files_missing(root: pathlib.Path, mutations: list[Mutation]) -> dict[str, str]:
    """Mutation id → a named test file that does not exist."""
    problems = {}
    for m in mutations:
        for node in m.tests:
            if not (root / node.split("::")[0]).is_file():
                problems[m.id] = f"test file of {node!r} not found"
    return problems


def make_copy(root: pathlib.Path, dest: pathlib.Path) -> pathlib.Path:
    """Copy the package, tests, scenarios and pyproject.toml of ``root`` into ``dest`` (no .pyc files;
    numba's cache files are kept so the compiled kernels are not rebuilt)."""
    dest.mkdir(parents=True, exist_ok=True)
    for name in COPIED:
        src = root / name
        if src.is_dir():
            shutil.copytree(src, dest / name, ignore=shutil.ignore_patterns("*.pyc", ".pytest_cache"))
        elif src.exists():
            shutil.copy2(src, dest / name)
    return dest


#: Environment variables by which pytest knows it runs on a CI machine (``_pytest.compat.running_on_ci``); there
#: it explains every failed comparison of two sequences by a full difflib diff of their reprs, unbounded: two PNGs'
#: bytes (tests/test_plotting.py) took more than 240 s, so a killed mutation looked like a hang. A mutation run
#: needs the verdict, not the diff: the runs' environment drops them.
CI_VARIABLES = ("CI", "BUILD_NUMBER")
#: Set by pytest-xdist in its workers, or by a user for the whole suite: a mutation's run is one plain pytest.
PYTEST_VARIABLES = ("PYTEST_ADDOPTS", "PYTEST_XDIST_WORKER", "PYTEST_XDIST_WORKER_COUNT", "PYTEST_XDIST_TESTRUNUID")


def _env(copy_root: pathlib.Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in CI_VARIABLES + PYTEST_VARIABLES}
    env.update(PYTHONPATH=str(copy_root), PYTHONDONTWRITEBYTECODE="1", MPLBACKEND="Agg", DRAKE_ALLOW_NETWORK="none",
               OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    return env


def check_import_location(copy_root: pathlib.Path) -> None:
    """The copy, not the working tree nor the editable install, is what the tests import."""
    code = "import tiltrotor_drake; print(tiltrotor_drake.__file__)"
    out = subprocess.run([sys.executable, "-c", code], cwd=copy_root, env=_env(copy_root), capture_output=True,
                         text=True, timeout=120, check=True).stdout.strip()
    if not pathlib.Path(out).resolve().is_relative_to(copy_root.resolve()):
        raise RuntimeError(f"the copy in {copy_root} imports tiltrotor_drake from {out}")


#: ``-n 0``: no xdist workers inside a mutation's run, whatever the suite's options say.
PYTEST_ARGS = ("-x", "-q", "-p", "no:cacheprovider", "-rf", "--no-header",
               *(("-n", "0") if importlib.util.find_spec("xdist") else ()))
#: Set in a test run's environment: "fork" in a fork server's child, "fresh" in a new interpreter.
RUN_KIND = "TILTROTOR_MUTATION_RUN"
#: A run that times out has its threads' stacks in its output: pytest's faulthandler dumps them when one
#: test has run this fraction of the timeout.
DUMP_AT = 0.8


def _pytest_args(tests: tuple[str, ...], timeout: float) -> list[str]:
    return [*PYTEST_ARGS, "-o", f"faulthandler_timeout={max(1.0, DUMP_AT * timeout):g}", *tests]


class ForkServer:
    """A process in the copy that has imported :data:`PRELOAD` and forks one child per pytest run."""

    def __init__(self, copy_root: pathlib.Path) -> None:
        self.copy_root = copy_root
        self.proc = subprocess.Popen([sys.executable, "-c", _SERVER, *PRELOAD], cwd=copy_root, env=_env(copy_root),
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        if self._read(600.0) != "ready":
            self.close()
            raise RuntimeError("the mutation fork server did not start")
        self._runs = 0

    def _read(self, timeout: float) -> str | None:
        ready, _, _ = select.select([self.proc.stdout], [], [], timeout)
        return self.proc.stdout.readline().strip() if ready else None

    def run(self, tests: tuple[str, ...], timeout: float) -> tuple[int, str]:
        self._runs += 1
        log = self.copy_root.parent / f"{self.copy_root.name}-run{self._runs}.log"
        request = {"args": _pytest_args(tests, timeout), "log": str(log), "env": {RUN_KIND: "fork"}}
        self.proc.stdin.write(json.dumps(request) + "\n")
        self.proc.stdin.flush()
        pid = json.loads(self._read(60.0))["pid"]
        reply = self._read(timeout)
        timed_out = reply is None
        if timed_out:
            os.kill(pid, signal.SIGKILL)
            reply = self._read(60.0)
        rc = json.loads(reply)["rc"]
        return (-1 if timed_out else rc), log.read_text() if log.exists() else ""

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.stdin.close()
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=10)


_SERVERS: dict[pathlib.Path, ForkServer] = {}


def run_pytest(copy_root: pathlib.Path, tests: tuple[str, ...], timeout: float = TIMEOUT_S,
               fork: bool = True) -> tuple[int, str, float]:
    """Run ``tests`` in the copy, stopping at the first failure; (return code, output, seconds); rc −1: timeout.

    Through the copy's fork server when one is running (:func:`run_all` starts them) and ``fork``, else in a
    new interpreter.
    """
    t0 = time.perf_counter()
    server = _SERVERS.get(copy_root) if fork else None
    if server is not None:
        rc, output = server.run(tests, timeout)
        return rc, output, time.perf_counter() - t0
    cmd = [sys.executable, "-m", "pytest", *_pytest_args(tests, timeout)]
    env = _env(copy_root) | {RUN_KIND: "fresh"}
    try:
        proc = subprocess.run(cmd, cwd=copy_root, env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired as err:
        out = "".join(s.decode() if isinstance(s, bytes) else (s or "") for s in (err.stdout, err.stderr))
        return -1, out, time.perf_counter() - t0
    return proc.returncode, proc.stdout + proc.stderr, time.perf_counter() - t0


def stacks(output: str, limit: int = 2500) -> str:
    """The threads' stacks that pytest's faulthandler wrote into ``output``, without pytest's and pluggy's own
    frames (the start of them), or ''."""
    start = output.find("Timeout (")
    if start < 0:
        return ""
    lines = [line for line in output[start:].splitlines() if not re.search(r"[/\\](_pytest|pluggy)[/\\]", line)]
    return "\n".join(lines)[:limit].rstrip()


def first_failure(output: str) -> str:
    """The node id of the first failing test in pytest's ``-rf`` summary."""
    match = re.search(r"^(?:FAILED|ERROR) (\S+)", output, flags=re.MULTILINE)
    return match.group(1) if match else ""


def apply(copy_root: pathlib.Path, m: Mutation) -> dict[pathlib.Path, str]:
    """Write the mutated files into the copy; return each one's original text (to restore)."""
    texts = mutated_texts(copy_root, m.resolve(copy_root))
    for file, (_, mutated) in texts.items():
        (copy_root / file).write_text(mutated, encoding="utf-8")
    return {copy_root / file: text for file, (text, _) in texts.items()}


def restore(originals: dict[pathlib.Path, str]) -> None:
    for path, text in originals.items():
        path.write_text(text, encoding="utf-8")


def run_mutation(copy_root: pathlib.Path, m: Mutation, timeout: float = TIMEOUT_S) -> Outcome:
    """Apply ``m`` to the copy, run its tests, restore the file.

    A run in a fork server's child that gives no result within ``timeout`` is run once more in a new
    interpreter (a forked child can hang on what its parent held at the fork, which says nothing of the
    mutation); the outcome is that run's, its detail naming the first one's timeout and stacks. A mutation
    whose tests hang in both is a ``timeout``, with the stacks of both runs."""
    try:
        originals = apply(copy_root, m)
    except LocateError as err:
        return Outcome(m, "missing", detail=str(err))
    note = ""
    try:
        rc, output, seconds = run_pytest(copy_root, m.tests, timeout)
        if rc == -1 and copy_root in _SERVERS:
            note = (f"the fork server's run gave no result within {timeout:g} s, this is a new interpreter's; "
                    f"its stacks: {stacks(output) or '(none written)'}")
            rc, output, more = run_pytest(copy_root, m.tests, timeout, fork=False)
            seconds += more
    finally:
        restore(originals)
    if rc == 1:
        return Outcome(m, "killed", first_failure(output) or "(failed)", seconds, note)
    if rc == 0:
        return Outcome(m, "survived", seconds=seconds, detail=note)
    if rc == -1:
        return Outcome(m, "timeout", seconds=seconds, detail=f"no result within {timeout:g} s; stacks: "
                       f"{stacks(output) or '(none written)'}" + (f"; before that, {note}" if note else ""))
    return Outcome(m, "error", seconds=seconds, detail=f"pytest exit code {rc}: " + output.strip().splitlines()[-1:][0]
                   if output.strip() else f"pytest exit code {rc}")


@contextlib.contextmanager
def copy_of_tree(root: pathlib.Path, dest: pathlib.Path, fork: bool = hasattr(os, "fork")):
    """A copy of ``root`` in ``dest`` that imports itself, with its fork server (when ``fork``) while in use."""
    copy_root = make_copy(root, dest)
    check_import_location(copy_root)
    if fork:
        _SERVERS[copy_root] = ForkServer(copy_root)
    try:
        yield copy_root
    finally:
        server = _SERVERS.pop(copy_root, None)
        if server is not None:
            server.close()


def baseline_tests(mutations: list[Mutation]) -> tuple[str, ...]:
    """Every test id that some mutation names, once each."""
    return tuple(dict.fromkeys(t for m in mutations for t in m.tests))


def run_baseline(copy_root: pathlib.Path, mutations: list[Mutation], timeout: float = TIMEOUT_S,
                 log=print) -> None:
    """Run the tests of ``mutations`` on the unmutated copy; a RuntimeError with pytest's last lines if any fails."""
    union = baseline_tests(mutations)
    rc, output, seconds = run_pytest(copy_root, union, timeout=max(timeout, 60.0 * len(union)))
    log(f"baseline: {len(union)} test ids, exit code {rc}, {seconds:.1f} s")
    if rc != 0:
        raise RuntimeError("the unmutated copy fails its tests, nothing can be concluded:\n"
                           + "\n".join(output.strip().splitlines()[-15:]))


def run_all(mutations: list[Mutation], root: pathlib.Path = ROOT, jobs: int = 1, baseline: bool = True,
            timeout: float = TIMEOUT_S, log=print, fork: bool = hasattr(os, "fork")) -> list[Outcome]:
    """Run every mutation (``jobs`` copies in parallel); the baseline first unless ``baseline`` is False.
    ``fork``: run the tests through a fork server per copy (POSIX; saves re-importing Drake for each run)."""
    problems = resolution_problems(root, mutations) | test_files_missing(root, mutations)
    outcomes: dict[str, Outcome] = {i: Outcome(next(m for m in mutations if m.id == i), "missing", detail=d)
                                    for i, d in problems.items()}
    todo = [m for m in mutations if m.id not in problems]
    with tempfile.TemporaryDirectory(prefix="tiltrotor-mutation-") as tmp, contextlib.ExitStack() as stack:
        copies = [stack.enter_context(copy_of_tree(root, pathlib.Path(tmp) / f"copy{j}", fork))
                  for j in range(max(1, min(jobs, len(todo) or 1)))]
        _run_copies(copies, todo, outcomes, baseline, timeout, log)
    return [outcomes[m.id] for m in mutations]


def _run_copies(copies: list[pathlib.Path], todo: list[Mutation], outcomes: dict[str, Outcome], baseline: bool,
                timeout: float, log) -> None:
    """The baseline on the first copy, then the mutations spread over the copies."""
    if baseline and todo:
        run_baseline(copies[0], todo, timeout, log)
    free = list(copies)

    def worker(m: Mutation) -> Outcome:
        copy_root = free.pop()
        try:
            return run_mutation(copy_root, m, timeout)
        finally:
            free.append(copy_root)

    with concurrent.futures.ThreadPoolExecutor(max_workers=len(copies)) as pool:
        for outcome in pool.map(worker, todo):
            outcomes[outcome.mutation.id] = outcome
            log(f"{outcome.mutation.id}: {outcome.status} {outcome.killer or outcome.detail} ({outcome.seconds:.1f} s)")


def markdown(outcomes: list[Outcome]) -> str:
    """The mutation table (mutation → killing test) and the score."""
    lines = ["| mutation | where | what it breaks | status | killed by |", "|---|---|---|---|---|"]
    notes = []
    for o in outcomes:
        short = o.detail if len(o.detail) <= 120 and "\n" not in o.detail else o.detail.splitlines()[0][:100] + " …"
        if short != o.detail or (o.killer and o.detail):
            notes.append(f"- `{o.mutation.id}`: {o.detail}")
            short += " (see below)"
        cell = f"`{o.killer}`" + (f" ({short})" if o.detail else "") if o.killer else short
        lines.append(f"| `{o.mutation.id}` | {o.mutation.where} | {o.mutation.why} | {o.status} | {cell} |")
    killed = sum(o.status == "killed" for o in outcomes)
    lines += ["", f"Mutation score: {killed}/{len(outcomes)} killed ({100.0 * killed / max(1, len(outcomes)):.0f} %)."]
    if notes:
        lines += ["", "Notes:", *notes]
    return "\n".join(lines) + "\n"


def list_resolutions(mutations: list[Mutation], root: pathlib.Path = ROOT, out=print) -> int:
    """Print where each mutation applies (module:function file:line:col-line:col per edit) or its problem;
    1 if any has one."""
    problems = test_files_missing(root, mutations)
    for m in mutations:
        try:
            where = "; ".join(r.describe() for r in m.resolve(root))
        except LocateError as err:
            problems[m.id] = str(err)
        out(f"{m.id:40s} " + (f"ERROR {problems[m.id]}" if m.id in problems else where))
    out(f"{len(mutations) - len(problems)}/{len(mutations)} entries resolve")
    return 1 if problems else 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tests.mutation.harness", description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="*", default=None, help="mutation ids to run (default: all)")
    parser.add_argument("--jobs", type=int, default=1, help="copies run in parallel (default 1)")
    parser.add_argument("--list", action="store_true",
                        help="print where each mutation applies (or why it cannot), run nothing")
    parser.add_argument("--no-baseline", action="store_true", help="skip the unmutated run of the tests")
    parser.add_argument("--markdown", default=None, help="also write the table to this file")
    args = parser.parse_args(argv)
    mutations = load_mutations()
    if args.only:
        unknown = set(args.only) - {m.id for m in mutations}
        if unknown:
            print(f"unknown mutation ids: {sorted(unknown)}", file=sys.stderr)
            return 2
        mutations = [m for m in mutations if m.id in args.only]
    if args.list:
        return list_resolutions(mutations)
    t0 = time.perf_counter()
    outcomes = run_all(mutations, jobs=args.jobs, baseline=not args.no_baseline,
                       log=lambda line: print(line, flush=True))
    text = markdown(outcomes)
    print(text)
    print(f"{time.perf_counter() - t0:.0f} s wall")
    if args.markdown:
        pathlib.Path(args.markdown).write_text(text)
    return 0 if all(o.status == "killed" for o in outcomes) else 1


if __name__ == "__main__":
    raise SystemExit(main())
