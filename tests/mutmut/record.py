"""Record surviving mutants as equivalent in ``equivalent.yaml``.

``python -m tests.mutmut.record WORKDIR MODULE MUTANT[,MUTANT...] "reason"`` appends one entry per mutant
(its mutated code read with ``mutmut show`` in the work directory of ``tests/mutmut/run.py``); an entry
already there for the same module and mutant is replaced.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import yaml

from tests.mutmut.run import EQUIVALENT_YAML, dotted, load_equivalents, mutated_text, show

HEADER = """\
# Surviving mutmut mutants that are equivalent to the original code (no behaviour can tell them apart),
# one entry each: module, mutant id (mutmut's name without the module), the mutated code, why.
# An entry matches only while the mutant's id and mutated code are unchanged (tests/mutmut/run.py).
# Add entries with `python -m tests.mutmut.record WORKDIR MODULE MUTANT "reason"`.
"""


def record(workdir: Path, module: str, mutants: list[str], reason: str) -> None:
    entries = load_equivalents()
    moddir = workdir / re.sub(r"\W", "_", module)
    for mutant in mutants:
        change = mutated_text(show(moddir, f"{dotted(module)}.{mutant}"))
        if not change:  # mutmut may be rewriting its files in a run that is still going: ask once more
            change = mutated_text(show(moddir, f"{dotted(module)}.{mutant}"))
        if not change:
            raise SystemExit(f"{mutant}: mutmut shows no diff in {moddir}")
        entries = [e for e in entries if not (e["module"] == module and e["mutant"] == mutant)]
        entries.append({"module": module, "mutant": mutant, "change": change, "reason": reason})
    entries.sort(key=lambda e: (e["module"], e["mutant"]))
    EQUIVALENT_YAML.write_text(HEADER + yaml.safe_dump(entries, sort_keys=False, allow_unicode=True, width=200))


if __name__ == "__main__":
    workdir, module, mutants, reason = sys.argv[1:5]
    record(Path(workdir), module, mutants.split(","), reason)
