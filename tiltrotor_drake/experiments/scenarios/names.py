"""Scenarios by name: the YAML files of the checkout's ``diagrams/`` or of the installed copy."""

import difflib
import pathlib

import yaml

from tiltrotor_drake.errors import ConfigError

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
            try:
                data = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
            except yaml.YAMLError:
                data = {}
            description = str(data.get("description", "")) if isinstance(data, dict) else ""
            found[path.stem] = (path.stem, description.strip().splitlines()[0] if description.strip() else "", path)
    return [found[k] for k in sorted(found)]

