"""Output folders that hold exactly one result: checked before the work, filled atomically after it.

``tiltrotor run --out D`` writes into a temporary sibling of D (``.D.partial-*``) and
renames it into place (:class:`RunOutput`), so D holds one run's files, never a mix of
two runs. An existing D that is a previous run's output is replaced; any other
non-empty D is refused unless ``overwrite``. Every problem with the path (a file, under a
file, not writable) is a one-line :class:`~tiltrotor_drake.errors.ConfigError` raised
before the run starts.
"""

from __future__ import annotations

import json
import os
import pathlib
import shutil
import tempfile
from collections.abc import Callable
from typing import Any

from tiltrotor_drake.errors import ConfigError

#: ``DataFrame.to_parquet`` options for a run's time series (float columns): without dictionary encoding,
#: which finds no repeated values there and was 40 % of the write (56 → 33 ms for a 100 s run's 8,334 × 75
#: frame, 3.4 → 2.9 MB, read no slower).
TIME_SERIES_PARQUET: dict[str, Any] = {"index": False, "use_dictionary": False}
#: File that marks a folder as the output of one ``tiltrotor run``.
RUN_MARKER = ".tiltrotor-run.json"
#: What a run wrote before the marker existed (such a folder counts as a run's output too).
_LEGACY_RUN_FILES = ("metrics.json", "scenario.yaml", "timeseries.csv")


def is_run_output(path: pathlib.Path) -> bool:
    """True if ``path`` holds the files of one earlier ``tiltrotor run``."""
    return (path / RUN_MARKER).is_file() or all((path / name).is_file() for name in _LEGACY_RUN_FILES)


def check_output_dir(path: str | pathlib.Path, option: str = "--out") -> pathlib.Path:
    """``path`` as an absolute folder that exists or can be created; a one-line ConfigError otherwise.

    Nothing is created. The nearest existing ancestor must be a writable directory.
    """
    out = pathlib.Path(path).expanduser().absolute()
    if out.exists() and not out.is_dir():
        raise ConfigError(f"{option} {path}: exists and is not a directory")
    ancestor = out
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise ConfigError(f"{option} {path}: {ancestor} is a file, not a directory")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise ConfigError(f"{option} {path}: {ancestor} is not writable")
    return out


def claim_job_dir(out_dir: str | pathlib.Path, manifest_name: str, manifest: dict[str, Any],
                  refusal: Callable[[dict[str, Any] | None], str], overwrite: bool = False,
                  subdirs: tuple[str, ...] = ()) -> pathlib.Path:
    """Make ``out_dir`` the folder of one resumable job (a sweep, a tuning study) described by ``manifest``.

    A new or empty folder gets ``manifest`` as JSON in ``manifest_name`` (written atomically) and the
    ``subdirs``; a folder holding the same manifest is resumed; anything else raises a one-line
    :class:`~tiltrotor_drake.errors.ConfigError` saying ``refusal(old manifest, or None when there is
    none)`` unless ``overwrite``, which deletes the folder first.
    """
    out = check_output_dir(out_dir)
    path = out / manifest_name
    if out.is_dir() and any(out.iterdir()):
        try:
            old = json.loads(path.read_text())
        except (OSError, ValueError):
            old = None
        if old != manifest and not overwrite:
            raise ConfigError(f"--out {out_dir}: {refusal(old)}; use another folder or --overwrite to start clean")
        if old != manifest:
            shutil.rmtree(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        for name in subdirs:
            (out / name).mkdir(exist_ok=True)
        if not path.exists():
            tmp = path.with_suffix(".tmp")
            tmp.write_text(json.dumps(manifest, indent=2))
            tmp.replace(path)
    except OSError as err:
        raise ConfigError(f"--out {out_dir}: cannot write there ({err.strerror or err})") from None
    return out


class RunOutput:
    """The ``--out`` folder of one run.

    Construct before the run (it checks the path and creates the staging folder, so an
    unwritable place fails at once), write the run into :attr:`staging`, then
    :meth:`commit` (or :meth:`discard` if the run did not finish).
    """

    def __init__(self, path: str | pathlib.Path, overwrite: bool = False, option: str = "--out") -> None:
        self.final = check_output_dir(path, option)
        if self.final.is_dir() and any(self.final.iterdir()) and not is_run_output(self.final) and not overwrite:
            raise ConfigError(f"{option} {path}: not empty and not the output of a run; "
                              "choose another folder or give --overwrite to replace it")
        try:
            self.final.parent.mkdir(parents=True, exist_ok=True)
            self.staging = pathlib.Path(tempfile.mkdtemp(prefix=f".{self.final.name}.partial-", dir=self.final.parent))
        except OSError as err:
            raise ConfigError(f"{option} {path}: cannot write there ({err.strerror or err})") from None

    def commit(self, marker: dict[str, Any]) -> pathlib.Path:
        """Mark the staged run and rename it into place, replacing what was there; return the folder."""
        (self.staging / RUN_MARKER).write_text(json.dumps(marker, indent=2, default=str))
        old = None
        if self.final.exists():
            old = self.final.with_name(f".{self.final.name}.old-{os.getpid()}")
            self.final.rename(old)
        self.staging.rename(self.final)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        return self.final

    def discard(self) -> None:
        """Remove the staged files (the run did not finish)."""
        shutil.rmtree(self.staging, ignore_errors=True)
