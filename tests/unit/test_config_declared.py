"""Every configuration key is declared once (``cdpr_tmd.config.keys.KEYS``), and the
schema, the docs' key table, the ``config`` docstring, ``paper.toml``'s comments and
``Case.describe()``'s units all agree with that declaration.
"""

from __future__ import annotations

import re
from importlib import resources
from pathlib import Path

import pytest

import cdpr_tmd.config as config
from cdpr_tmd import Case, ConfigError, Settling, load_config
from cdpr_tmd.config.keys import (
    DOCS_BEGIN,
    DOCS_END,
    KEYS,
    SCHEMA,
    docs_with_key_table,
    key_table_markdown,
)
from cdpr_tmd.model.params import FILE_KEYS, INTEGER, NUMBER, PARAMETERS, STRING

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib  # type: ignore[no-redef]

ROOT = Path(__file__).resolve().parents[2]
PAPER_TOML = resources.files("cdpr_tmd").joinpath("data/paper.toml").read_text(encoding="utf-8")


def test_docs_key_table_is_in_sync():
    """Regenerating docs/parameters.md's key table gives the same text."""
    text = (ROOT / "docs" / "parameters.md").read_text(encoding="utf-8")
    assert DOCS_BEGIN in text and DOCS_END in text
    assert docs_with_key_table(text) == text, (
        "docs/parameters.md is out of date: run python -m cdpr_tmd.config docs/parameters.md"
    )
    for k in KEYS.values():
        assert f"| `{k.path}` |" in text


def test_docs_with_key_table_replaces_only_the_marked_part():
    stale = f"intro\n{DOCS_BEGIN}\n| old |\n{DOCS_END}\noutro\n"
    new = docs_with_key_table(stale)
    assert new == f"intro\n{DOCS_BEGIN}\n{key_table_markdown()}{DOCS_END}\noutro\n"
    with pytest.raises(ValueError, match="markers"):
        docs_with_key_table("no markers here")


def test_schema_is_derived_from_the_key_table():
    expect: dict[str, dict[str, str]] = {}
    for k in KEYS.values():
        expect.setdefault(k.section, {})[k.name] = k.kind
    assert config.SCHEMA == SCHEMA == expect
    # The physical keys come from the model's declarations, unchanged.
    for path, k in PARAMETERS.items():
        assert KEYS[path] is k


def test_every_key_is_documented_with_a_range():
    for k in KEYS.values():
        assert k.doc, k.path
        if k.kind in (NUMBER, INTEGER):
            assert k.lo is not None and k.hi is not None, f"{k.path} needs a documented range"
        if k.kind == STRING:
            assert k.choices or k.path in FILE_KEYS, k.path


def test_config_docstring_lists_every_key():
    doc = config.__doc__
    for k in KEYS.values():
        assert f"``{k.path}``\n    {k.doc}: {k.allowed()}" in doc


def _paper_toml_lines():
    """(section, key, value text, comment) for each key line of paper.toml."""
    section = None
    for line in PAPER_TOML.splitlines():
        m = re.fullmatch(r"\[(\w+)\]", line)
        if m:
            section = m.group(1)
            continue
        if not line or line.startswith("#"):
            continue
        m = re.fullmatch(r"(\w+) = (.*?)  # (.*)", line)
        assert m, f"paper.toml line without the declared comment: {line!r}"
        yield section, m.group(1), m.group(2), m.group(3)


def test_paper_toml_comments_equal_the_declarations():
    seen = []
    parsed = tomllib.loads(PAPER_TOML)
    for section, name, value, comment in _paper_toml_lines():
        path = f"{section}.{name}"
        assert path in KEYS, f"paper.toml has an undeclared key {path}"
        assert comment == KEYS[path].comment(), path
        # The line was split correctly: its value text is the parsed value.
        assert tomllib.loads(f"v = {value}")["v"] == parsed[section][name]
        seen.append(path)
    assert sorted(seen) == sorted(KEYS), "every declared key appears once in paper.toml"
    assert len(seen) == len(set(seen))


def test_default_values_are_inside_their_declared_ranges():
    cfg = load_config()
    for k in KEYS.values():
        v = cfg[k.section][k.name]
        if k.kind in (NUMBER, INTEGER):
            k.check(v, allow_zero=bool(k.zero_ok))


def test_describe_units_come_from_the_table():
    d = Case.paper().describe()
    units = d["units"]
    for section in ("robot", "pose", "tmd", "excitation", "settling", "solver"):
        for name in d[section]:
            path = f"{section}.{name}"
            if path != "settling.band":
                assert units[path] == KEYS[path].unit, path
    assert units["cable.stiffness"] == "N/m" and units["cable.damping"] == "N s/m"
    assert units["settling.band"] == ""  # relative: a fraction of the peak
    absolute = Case.paper().replace(settling=Settling("absolute", 1e-3))
    assert absolute.describe()["units"]["settling.band"] == "m"
    assert units["natural_frequency"] == "rad/s" and units["rest_lengths"] == "m"
    # The JSON shape other code reads is unchanged.
    assert set(d["cable"]) == {"stiffness_law", "damping_law"}
    assert d["tmd"] == {"mass": 0.057, "stiffness": 22.6, "damping": 0.25, "enabled": True}
    assert d["model"] == "nonlinear"


@pytest.mark.parametrize("path", [p for p, k in KEYS.items() if k.kind in (NUMBER, INTEGER)])
def test_out_of_range_message_names_the_key_and_the_declared_range(path):
    """Above the declared maximum: refused at load, naming the key and its range."""
    k = KEYS[path]
    over = k.hi + 1 if k.kind == INTEGER else (k.hi * 10 if k.hi > 0 else k.hi + 1.0)
    item = f"{path}={over}" if k.kind == INTEGER else f"{path}={over!r}"
    with pytest.raises(ConfigError) as info:
        load_config(overrides=[item])
    assert info.value.key == path
    assert k.range_text() in info.value.message
