"""The mutation check CI runs within its time budget.

``python -m tests.mutmut.ci --base REF [--budget S]`` runs every mutant of the modules of
``modules.yaml`` that ``git diff --name-only REF`` lists (the modules a change touches);
``python -m tests.mutmut.ci --sample N --seed S [--budget S]`` runs a fixed random sample of N
mutants drawn (with that seed) from all the modules' mutants. With ``--base`` and no module
touched, the sample runs instead when ``--sample`` is given, else nothing.

The mutants are enumerated with mutmut's own generator, so the sample names exactly the mutants
``mutmut run`` makes. Modules run one after another (``tests/mutmut/run.py``); when the budget is
spent the remaining mutants are reported as not run. The exit code is 1 when a mutant that ran
survived and is not recorded in ``equivalent.yaml``, else 0.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import random
import re
import subprocess
import sys
import tempfile
import time

from tests.mutmut.run import ROOT, dotted, load_modules, report, run_module


def mutant_names(module: str) -> list[str]:
    """The names mutmut gives the mutants of ``module`` (``tiltrotor_drake.x.y.x_f__mutmut_3``)."""
    from mutmut.mutation.file_mutation import mutate_file_contents
    from mutmut.utils.format_utils import get_mutant_name

    path = pathlib.Path(module)
    mutated = mutate_file_contents(str(path), (ROOT / path).read_text())
    return [get_mutant_name(path, name) for name in mutated.mutant_names]


def changed_modules(base: str, modules: list[str]) -> list[str]:
    out = subprocess.run(["git", "diff", "--name-only", base], cwd=ROOT, capture_output=True, text=True, check=True)
    changed = set(out.stdout.split())
    return [m for m in modules if m in changed]


def sample(modules: list[str], n: int, seed: int) -> dict[str, list[str]]:
    """N mutants drawn uniformly (fixed by ``seed``) from all the modules' mutants, grouped by module."""
    cwd = os.getcwd()
    os.chdir(ROOT)  # mutmut reads its configuration from the working directory
    try:
        everything = sorted(name for module in modules for name in mutant_names(module))
    finally:
        os.chdir(cwd)
    chosen = random.Random(seed).sample(everything, min(n, len(everything)))
    return {m: sorted(c for c in chosen if c.startswith(dotted(m) + ".")) for m in modules if
            any(c.startswith(dotted(m) + ".") for c in chosen)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", help="git ref: run the mutants of the modules changed against it")
    parser.add_argument("--sample", type=int, help="run a random sample of this many mutants")
    parser.add_argument("--seed", type=int, default=0, help="seed of the sample")
    parser.add_argument("--budget", type=float, default=1200.0, help="seconds for the whole check")
    parser.add_argument("--workdir", type=pathlib.Path, help="scratch directory (default: a temporary one)")
    args = parser.parse_args(argv)
    if args.base is None and args.sample is None:
        parser.error("give --base REF, --sample N, or both")
    table = load_modules()
    plan: dict[str, list[str] | None] = {}
    if args.base is not None:
        plan = {m: None for m in changed_modules(args.base, list(table))}
        print(f"modules changed against {args.base}: {', '.join(plan) or 'none'}")
    if not plan and args.sample:
        plan = sample(list(table), args.sample, args.seed)
        print(f"sample of {sum(len(v) for v in plan.values())} mutants (seed {args.seed})")
    deadline = time.monotonic() + args.budget
    failed = False
    with tempfile.TemporaryDirectory(prefix="mutmut-ci-") as tmp:
        base = args.workdir or pathlib.Path(tmp)
        for module, names in plan.items():
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                print(f"{module}: not run (budget spent)")
                continue
            result = run_module(module, table[module], base / re.sub(r"\W", "_", module), names, remaining)
            report(result)
            failed |= bool(result.survivors)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
