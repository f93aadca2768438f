"""Scenarios by name (the YAML files of the checkout's ``diagrams/`` or of the installed copy), and the rules
for names and free text in config files.

A name (a scenario's, a sweep's) becomes part of file names and starts every progress line, so
:func:`check_name` keeps it short and of a safe character set: ASCII letters, digits and ``_ - . + %``,
starting with a letter, a digit or ``_``, without ``..``: no path separator, no control character,
nothing that reads as a hidden file or an option. :func:`check_text` keeps a description printable. :func:`name_rule` and
:func:`text_rule` attach them to a field with :func:`~tiltrotor_drake.experiments.schema.rules`.
"""

import difflib
import functools
import pathlib
import re

from tiltrotor_drake.errors import ConfigError
from tiltrotor_drake.experiments.schema import Rule, load_yaml_file

#: Longest scenario name [characters].
MAX_NAME_CHARS = 100
#: Longest name of a sweep or tuning specification [characters]: its runs are named
#: ``<name>_<case id>``, and a case id has up to 36 characters.
MAX_SPEC_NAME_CHARS = 64
#: Longest scenario description [characters].
MAX_DESCRIPTION_CHARS = 2000
#: What ``tiltrotor list`` shows of a description: its first line, up to this many characters.
LISTED_DESCRIPTION_CHARS = 160

_NOT_NAME_CHAR = re.compile(r"[^A-Za-z0-9_.+%-]").search
_CONTROL = re.compile(r"[\x00-\x08\x0b-\x1f\x7f-\x9f]").search


def check_name(value: str, where: str, max_chars: int = MAX_NAME_CHARS) -> None:
    """Raise :class:`~tiltrotor_drake.errors.ConfigError` (``where: …``) unless ``value`` is a name.

    A name has 1 to ``max_chars`` characters: ASCII letters, digits and ``_ - . + %``; it starts with
    a letter, a digit or ``_`` and holds no ``..``.
    """
    if not isinstance(value, str) or not value:
        raise ConfigError(f"{where}: must be a non-empty string, got {value!r:.60}")
    if len(value) > max_chars:
        raise ConfigError(f"{where}: at most {max_chars} characters, got {len(value):,}")
    bad = _NOT_NAME_CHAR(value)
    if bad:
        raise ConfigError(f"{where}: the character {bad.group()!r} may not appear in a name "
                          "(letters, digits and _ - . + % may)")
    if value[0] in ".+%-":
        raise ConfigError(f"{where}: must start with a letter, a digit or _, got {value[0]!r}")
    if ".." in value:
        raise ConfigError(f"{where}: may not hold '..'")


def check_text(value: str, where: str, max_chars: int = MAX_DESCRIPTION_CHARS) -> None:
    """Raise :class:`~tiltrotor_drake.errors.ConfigError` unless ``value`` has at most ``max_chars``
    characters and no control character other than tab and newline."""
    if not isinstance(value, str):
        raise ConfigError(f"{where}: must be a string, got {value!r:.60}")
    if len(value) > max_chars:
        raise ConfigError(f"{where}: at most {max_chars:,} characters, got {len(value):,}")
    bad = _CONTROL(value)
    if bad:
        raise ConfigError(f"{where}: the control character {bad.group()!r} may not appear (tab and newline may)")


def name_rule(max_chars: int = MAX_NAME_CHARS) -> Rule:
    """The :class:`~tiltrotor_drake.experiments.schema.Rule` of a name field (:func:`check_name`)."""
    return Rule(check=functools.partial(check_name, max_chars=max_chars),
                note=f"a name: 1–{max_chars} characters, ASCII letters, digits and ``_ - . + %``, starting with "
                     "a letter, a digit or ``_``, without ``..``")


def text_rule(max_chars: int = MAX_DESCRIPTION_CHARS) -> Rule:
    """The :class:`~tiltrotor_drake.experiments.schema.Rule` of a free-text field (:func:`check_text`)."""
    return Rule(check=functools.partial(check_text, max_chars=max_chars),
                note=f"at most {max_chars:,} characters; no control characters but tab and newline")

#: The scenario YAMLs of the repository (a source checkout or an editable install) ...
SOURCE_SCENARIO_DIR = pathlib.Path(__file__).resolve().parents[3] / "diagrams"
#: ... and the copy a wheel carries (setup.py copies diagrams/ into the package).
PACKAGED_SCENARIO_DIR = pathlib.Path(__file__).resolve().parents[2] / "scenario_files"


def scenario_directories() -> list[pathlib.Path]:
    """Where scenarios are found by name: the checkout's ``diagrams/``, then the installed copy."""
    return [d for d in (SOURCE_SCENARIO_DIR, PACKAGED_SCENARIO_DIR) if d.is_dir()]


def find_scenario(name_or_path: str | pathlib.Path) -> pathlib.Path:
    """The YAML file of a scenario given by path (``diagrams/helix.yaml``) or by name (``helix``).

    A path that exists wins; otherwise the name (with or without ``.yaml``) is looked up in
    :func:`scenario_directories`. Raises :class:`~tiltrotor_drake.errors.ConfigError` listing the embedded names,
    with the closest one to a misspelt name.
    """
    path = pathlib.Path(name_or_path)
    if path.is_file():
        return path
    if path.is_dir():
        raise ConfigError(f"{path}: is a directory, not a scenario file")
    if path.parent == pathlib.Path("."):
        stem = path.name[:-5] if path.name.endswith(".yaml") else path.name
        for directory in scenario_directories():
            candidate = directory / f"{stem}.yaml"
            if candidate.is_file():
                return candidate
    known = [name for name, _, _ in list_scenarios()]
    raise ConfigError(f"{name_or_path}: no such scenario file or embedded scenario{_did_you_mean(path, known)} "
                      f"(embedded: {', '.join(known)})")


def _did_you_mean(path: pathlib.Path, known: list[str]) -> str:
    """`` (did you mean 'helix'?)`` for a bare name close to an embedded one (as a misspelt ``--set`` field
    gets), else nothing."""
    if path.parent != pathlib.Path("."):
        return ""
    stem = path.name.removesuffix(".yaml")
    close = difflib.get_close_matches(stem, known, n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def list_scenarios() -> list[tuple[str, str, pathlib.Path]]:
    """The embedded scenarios: (name, one-line description, path), sorted by name."""
    found: dict[str, tuple[str, str, pathlib.Path]] = {}
    for directory in scenario_directories():
        for path in sorted(directory.glob("*.yaml")):
            if path.stem in found:
                continue
            found[path.stem] = (path.stem, _listed_description(path), path)
    return [found[k] for k in sorted(found)]


def _listed_description(path: pathlib.Path) -> str:
    """The first line of a scenario file's description, at most :data:`LISTED_DESCRIPTION_CHARS`
    characters without control characters; empty when the file has none or is not a scenario."""
    try:
        description = load_yaml_file(path, "scenario").get("description", "")
    except ConfigError:
        return ""
    lines = str(description).strip().splitlines()
    first = "".join(c for c in lines[0] if not _CONTROL(c)) if lines else ""
    return first if len(first) <= LISTED_DESCRIPTION_CHARS else first[:LISTED_DESCRIPTION_CHARS - 1] + "…"

