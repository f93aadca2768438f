"""Run mutmut over whole modules, one module at a time, and score them against the recorded equivalents.

For each module of ``modules.yaml`` (or those named on the command line) the runner copies the
package, the tests, the scenario YAMLs and pyproject.toml into a scratch directory (the working
tree is never touched), narrows the copy's ``[tool.mutmut]`` table to that module (``only_mutate``)
and its tests (``pytest_add_cli_args_test_selection``), and runs ``nice -n 19 mutmut run
--max-children 1`` there. The verdicts are read from mutmut's ``.meta`` files; a survivor listed in
``equivalent.yaml`` (same module, same mutant id, same mutated text) counts as equivalent, any other
survivor, time-out or mutant without tests counts against the score.

``python -m tests.mutmut.run [MODULE ...] [--workdir DIR] [--names NAME ...] [--budget S] [--json F]``
prints one line per module (killed / non-equivalent, score, seconds) and each survivor with its
diff; it exits non-zero when a module has a non-equivalent survivor.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import pathlib
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import tomllib

import yaml

ROOT = pathlib.Path(__file__).resolve().parents[2]
HERE = pathlib.Path(__file__).resolve().parent
MODULES_YAML = HERE / "modules.yaml"
EQUIVALENT_YAML = HERE / "equivalent.yaml"
COPIED = ("tiltrotor_drake", "tests", "diagrams", "pyproject.toml")
#: mutmut exit codes that count as killed: a test failed (1), pytest's internal error (3), the type check
#: (37), the CPU-time limit (36, ±24, 152, 255: the mutant hangs) or a segfault (-11).
KILLED = {1, 3, 37, 36, 24, -24, 152, 255, -11}
#: Not a verdict: not run yet (None) or interrupted (2, or -9 when the budget stopped mutmut).
NOT_CHECKED = {None, 2, -9}
SCORE_TARGET = 0.90


def load_modules() -> dict[str, list[str]]:
    return yaml.safe_load(MODULES_YAML.read_text())


def load_equivalents() -> list[dict]:
    if not EQUIVALENT_YAML.exists():
        return []
    return yaml.safe_load(EQUIVALENT_YAML.read_text()) or []


def dotted(module: str) -> str:
    """``tiltrotor_drake/sensing/link.py`` → ``tiltrotor_drake.sensing.link`` (mutmut's key prefix)."""
    return module.removesuffix(".py").replace("/", ".")


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    return json.dumps(value)


def narrowed_pyproject(text: str, module: str, tests: list[str]) -> str:
    """pyproject.toml with its ``[tool.mutmut]`` table narrowed to ``module`` and ``tests``."""
    table = dict(tomllib.loads(text)["tool"]["mutmut"])
    table["only_mutate"] = [module]
    table["pytest_add_cli_args_test_selection"] = tests
    kept, skipping = [], False
    for line in text.splitlines():
        if line.startswith("["):
            skipping = line.strip() == "[tool.mutmut]"
        if not skipping:
            kept.append(line)
    body = "\n".join(f"{key} = {_toml_value(value)}" for key, value in table.items())
    return "\n".join(kept) + "\n\n[tool.mutmut]\n" + body + "\n"


def prepare(workdir: pathlib.Path, module: str, tests: list[str]) -> list[str]:
    """Copy the project into ``workdir`` and narrow its mutmut config (test files not written yet are left out)."""
    tests = [t for t in tests if not t.startswith("tests/") or (ROOT / t).exists()]
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.nbi", "*.nbc", ".pytest_cache")
    for name in COPIED:
        src, dst = ROOT / name, workdir / name
        if src.is_dir():
            shutil.copytree(src, dst, ignore=ignore, dirs_exist_ok=True)
        else:
            shutil.copy2(src, dst)
    (workdir / "pyproject.toml").write_text(narrowed_pyproject((ROOT / "pyproject.toml").read_text(), module, tests))
    return tests


@dataclasses.dataclass
class ModuleResult:
    module: str
    exit_code_by_key: dict[str, int | None]
    diffs: dict[str, str]
    equivalent: set[str]
    seconds: float

    def keys_with(self, codes) -> list[str]:
        return sorted(k for k, v in self.exit_code_by_key.items() if v in codes)

    @property
    def killed(self) -> list[str]:
        return self.keys_with(KILLED)

    @property
    def checked(self) -> list[str]:
        return [k for k, v in self.exit_code_by_key.items() if v not in NOT_CHECKED]

    @property
    def survivors(self) -> list[str]:
        """Checked mutants that no test killed and that are not recorded as equivalent."""
        return sorted(k for k in self.checked if k not in self.killed and k not in self.equivalent)

    @property
    def score(self) -> float:
        non_equivalent = len(self.checked) - len([k for k in self.checked if k in self.equivalent])
        return len(self.killed) / non_equivalent if non_equivalent else 1.0


def mutated_text(diff: str) -> str:
    """The added lines of a mutant's diff, stripped (what ``equivalent.yaml`` records as ``change``)."""
    return " / ".join(line[1:].strip() for line in diff.splitlines() if line.startswith("+") and not line.startswith("+++"))


def show(workdir: pathlib.Path, key: str) -> str:
    out = subprocess.run([sys.executable, "-m", "mutmut", "show", key], cwd=workdir, capture_output=True, text=True)
    return out.stdout


def collect(workdir: pathlib.Path, module: str, seconds: float, names: list[str] | None = None) -> ModuleResult:
    meta = workdir / "mutants" / (module + ".meta")
    codes = json.loads(meta.read_text())["exit_code_by_key"] if meta.exists() else {}
    if names:
        codes = {k: v for k, v in codes.items() if k in names}
    equivalents = [e for e in load_equivalents() if e["module"] == module]
    diffs, equivalent = {}, set()
    for key, code in codes.items():
        if code in NOT_CHECKED or code in KILLED:
            continue
        diffs[key] = show(workdir, key)
        short = key.rpartition(".")[2]
        for entry in equivalents:
            if entry["mutant"] == short and entry["change"] == mutated_text(diffs[key]):
                equivalent.add(key)
    return ModuleResult(module, codes, diffs, equivalent, seconds)


def run_module(module: str, tests: list[str], workdir: pathlib.Path, names: list[str] | None = None,
               budget: float | None = None) -> ModuleResult:
    """Run mutmut on ``module`` in ``workdir`` (its mutants named ``names``, or all) and collect the verdicts."""
    workdir.mkdir(parents=True, exist_ok=True)
    tests = prepare(workdir, module, tests)
    log = open(workdir / "mutmut.log", "a")
    env = dict(os.environ, DRAKE_ALLOW_NETWORK="none", MPLBACKEND="Agg", PYTHONDONTWRITEBYTECODE="1")
    start = time.monotonic()
    cmd = ["nice", "-n", "19", sys.executable, "-m", "mutmut", "run", "--max-children", "1", *(names or [])]
    proc = subprocess.Popen(cmd, cwd=workdir, stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True)
    try:
        proc.wait(timeout=budget)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    log.close()
    return collect(workdir, module, time.monotonic() - start, names)


def report(result: ModuleResult, out=sys.stdout) -> None:
    checked, equiv = len(result.checked), len(result.equivalent)
    print(f"{result.module}: {len(result.killed)}/{checked - equiv} killed ({result.score:.1%}), {equiv} equivalent, "
          f"{len(result.exit_code_by_key) - checked} not checked, {result.seconds:.0f} s", file=out)
    for key in result.survivors:
        code = result.exit_code_by_key[key]
        print(f"  survivor {key} (exit {code}): {mutated_text(result.diffs.get(key, ''))}", file=out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("modules", nargs="*", help="module paths (default: every module of modules.yaml)")
    parser.add_argument("--workdir", type=pathlib.Path, help="scratch directory (kept; default: a temporary one)")
    parser.add_argument("--names", nargs="*", help="only these mutants (mutmut names)")
    parser.add_argument("--budget", type=float, help="seconds per module before mutmut is stopped")
    parser.add_argument("--json", type=pathlib.Path, help="write the verdicts here")
    args = parser.parse_args(argv)
    table = load_modules()
    modules = args.modules or list(table)
    failed, summary = False, {}
    with tempfile.TemporaryDirectory(prefix="mutmut-") as tmp:
        base = args.workdir or pathlib.Path(tmp)
        for module in modules:
            names = [n for n in (args.names or []) if n.startswith(dotted(module) + ".")] or None
            if args.names and not names:
                continue
            result = run_module(module, table[module], base / re.sub(r"\W", "_", module), names, args.budget)
            report(result)
            failed |= bool(result.survivors) or not result.checked
            summary[module] = {"exit_code_by_key": result.exit_code_by_key, "seconds": result.seconds,
                               "equivalent": sorted(result.equivalent), "score": result.score}
    if args.json:
        args.json.write_text(json.dumps(summary, indent=1))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
