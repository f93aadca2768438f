"""The strict YAML reader and the field rules (experiments/schema.py), against PyYAML and by construction."""

import math
import pathlib
import re
from dataclasses import dataclass

import pytest
import yaml

from tiltrotor_drake.errors import ConfigError
from tiltrotor_drake.experiments import schema
from tiltrotor_drake.experiments.schema import (
    POSITIVE,
    between,
    build,
    check_rules,
    check_types,
    field_rules,
    interval,
    load_yaml_file,
    parse_yaml,
    replaced,
    rules,
    vector,
)

DIAGRAMS = sorted((pathlib.Path(__file__).parent.parent / "diagrams").glob("*.yaml"))


@pytest.mark.parametrize("path", DIAGRAMS, ids=[p.name for p in DIAGRAMS])
def test_same_data_as_pyyaml_safe_loader(path):
    text = path.read_text()
    assert parse_yaml(text, path.name) == yaml.safe_load(text)


def test_scalars_resolve_as_pyyaml_plus_yaml_1_2_floats():
    text = "a: 1\nb: -0.5\nc: 0x1F\nd: .inf\ne: yes\nf: ~\ng: '1e3'\nh: 1_000\n"
    assert parse_yaml(text) == yaml.safe_load(text)
    assert parse_yaml("a: 1e3\nb: -2E-4\nc: .5e1\n") == {"a": 1000.0, "b": -2e-4, "c": 5.0}
    assert math.isnan(parse_yaml("a: .nan\n")["a"])


def test_anchors_merge_keys_and_errors_with_lines():
    assert parse_yaml("base: &b {x: 1, y: 2}\nd:\n  <<: *b\n  y: 3\n")["d"] == {"x": 1, "y": 3}
    with pytest.raises(ConfigError, match=r"^f\.yaml:3: duplicate key 'x' \(first at line 2\)$"):
        parse_yaml("a:\n  x: 1\n  x: 2\n", "f.yaml")
    with pytest.raises(ConfigError, match=r"^f\.yaml:3:1: not valid YAML: .*\(while parsing a flow sequence at line 2\)$"):
        parse_yaml("a: 1\nb: [1\n", "f.yaml")


def test_the_c_parser_route_reads_what_csafeloader_reads():
    """The event reader (it exists for speed; ``tiltrotor bench --section yaml`` times it against
    yaml.CSafeLoader) gives the same data as CSafeLoader on a long scenario table."""
    if not hasattr(yaml, "CSafeLoader"):
        pytest.skip("PyYAML without libyaml")
    text = "".join(f"- [{i * 0.001:.6f}, {i * 0.002:.6f}, 1.5]\n" for i in range(20_000))
    assert parse_yaml(text) == yaml.load(text, Loader=yaml.CSafeLoader)


@rules(radius=POSITIVE, center=vector(2), count=between(1, 5))
@dataclass
class _Demo:
    radius: float = 1.0
    center: list[float] | None = None
    count: int = 1
    height: float = 0.0  # no rule: must still be finite


@pytest.mark.parametrize("data, message", [
    ({"radius": 0.0}, r"^radius: must be positive, got 0\.0$"),
    ({"center": [0.0]}, r"^center: must have 2 entries, got 1$"),
    ({"center": [0.0, math.inf]}, r"^center\[1\]: must be finite, got inf$"),
    ({"count": 6}, r"^count: must be in \[1, 5\], got 6$"),
    ({"height": math.nan}, r"^height: must be finite, got nan$"),
])
def test_rules_name_the_field(data, message):
    check_types(_Demo, data, "")
    with pytest.raises(ConfigError, match=message):
        check_rules(build(_Demo, data))


def test_a_rule_for_a_missing_field_is_a_programming_error():
    @rules(radiu=POSITIVE)
    @dataclass
    class Typo:
        radius: float = 1.0

    with pytest.raises(TypeError, match="unknown fields"):
        field_rules(Typo)


@replaced(old="span[1]")
@rules(span=interval(".inf: open"))
@dataclass
class _Box:
    span: list[float] | None = None


@pytest.mark.parametrize("span", [[0.0, 1.0], [-math.inf, 1.0], [0.0, math.inf], [-math.inf, math.inf]])
def test_an_interval_may_be_open_on_either_side(span):
    check_types(_Box, {"span": span}, "")
    check_rules(build(_Box, {"span": span}))


@pytest.mark.parametrize("span, message", [
    ([1.0, 0.0], r"^span: must be \[lower, upper\] with lower < upper, got \[1\.0, 0\.0\]$"),
    ([1.0, 1.0], r"^span: must be \[lower, upper\] with lower < upper, got \[1\.0, 1\.0\]$"),
    ([math.inf, math.inf], r"^span: must be \[lower, upper\] with lower < upper"),
    ([math.nan, 1.0], r"^span\[0\]: must be finite or \.inf \(\.inf: open\), got nan$"),
    ([0.0], r"^span: must have 2 entries, got 1$"),
])
def test_an_interval_names_the_field(span, message):
    with pytest.raises(ConfigError, match=message):
        check_rules(build(_Box, {"span": span}))


def test_a_replaced_field_says_what_replaces_it():
    with pytest.raises(ConfigError, match=r"^box\.old: no longer a field: set box\.span\[1\] instead$"):
        check_types(_Box, {"old": 1.0}, "box")
    with pytest.raises(ConfigError, match=r"^spam: unknown field \(did you mean 'span'\?\)$"):
        check_types(_Box, {"spam": 1.0}, "")


def _alias_bomb(levels: int, width: int = 10) -> str:
    """``a0: &a0 [1, 1, …]``, ``a1: &a1 [*a0, *a0, …]``, …: a few hundred bytes standing for width**levels values."""
    lines = [f"a0: &a0 [{', '.join(['1'] * width)}]"]
    lines += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * width)}]" for i in range(1, levels)]
    return "\n".join(lines) + "\n"


def test_aliases_may_not_stand_for_more_than_the_limit():
    data = parse_yaml(_alias_bomb(4))  # 10**4 values: allowed, shared (not copied)
    assert len(data["a3"]) == 10 and data["a3"][0] is data["a2"]
    with pytest.raises(ConfigError, match=r"^b\.yaml:6: the aliases stand for more than 1,000,000 values; "
                                          r"write the data without them$"):
        parse_yaml(_alias_bomb(9), "b.yaml")  # 10**9 values; refused at line 6, the first to pass 10**6
    merged = parse_yaml("base: &b {x: 1, y: 2}\nc:\n  <<: *b\nd:\n  <<: *b\n  y: 3\n")  # the usual use is untouched
    assert merged["c"] == {"x": 1, "y": 2} and merged["d"] == {"x": 1, "y": 3}


def test_a_file_larger_than_the_limit_is_refused_before_it_is_read(tmp_path, monkeypatch):
    path = tmp_path / "big.yaml"
    path.write_text("name: x\n" + "# padding\n" * 20)
    assert schema.MAX_FILE_BYTES >= 10_000_000  # a 10 MB scenario of waypoints loads
    assert load_yaml_file(path) == {"name": "x"}
    monkeypatch.setattr(schema, "MAX_FILE_BYTES", 100)
    with pytest.raises(ConfigError, match=rf"^{re.escape(str(path))}: 208 bytes, more than the 100 a scenario file may have$"):
        load_yaml_file(path)
