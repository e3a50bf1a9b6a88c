"""The self-check (``cdpr-tmd reproduce --check``, :mod:`cdpr_tmd.workflows.selfcheck`):
the shipped references load and are packaged, the comparison flags exactly the numbers
out of tolerance (edges included), and the CLI path, with ``reproduce`` replaced by one
returning a stored summary (the real run is tests/regression and about a minute)."""

from __future__ import annotations

import copy
import fnmatch
import json
import math
import sys
from pathlib import Path

import pytest

from cdpr_tmd.cli.main import main
from cdpr_tmd.config import load_config
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.workflows import selfcheck
from cdpr_tmd.workflows.selfcheck import (
    REFERENCES,
    Reference,
    check_summary,
    compare,
    load_references,
    lookup,
    moved,
    references_path,
)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[2]


def summary_of(refs) -> dict:
    """A summary holding every reference's value in its place (a stored summary)."""
    out: dict = {}
    for r in refs:
        *parents, last = r.name.split(".")
        d = out
        for p in parents:
            d = d.setdefault(p, {})
        d[last] = copy.deepcopy(r.value)
    return out


def test_the_references_load_and_are_shipped():
    refs = load_references()
    assert len(refs) == len({r.name for r in refs}) >= 30
    data = selfcheck.read_references()
    for cls in data["tolerances"].values():
        assert cls["why"]
    for r in refs:
        assert r.value is not None, r.name
        if r.format:
            format(r.value, r.format)
    assert references_path().is_file()
    patterns = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"][
        "package-data"
    ]["cdpr_tmd"]
    assert any(fnmatch.fnmatch(REFERENCES, p) for p in patterns)


def test_a_summary_equal_to_the_references_passes():
    refs = load_references()
    comparisons = check_summary(summary_of(refs))
    assert [c.name for c in comparisons] == [r.name for r in refs]
    assert moved(comparisons) == []
    assert selfcheck.check_lines(comparisons)[-1].startswith("self-check: all ")


def test_one_number_moved_is_named():
    refs = load_references()
    s = summary_of(refs)
    name = "sweep.optimum_settling_time"
    s["sweep"]["optimum_settling_time"] *= 1 + 3e-6  # its tolerance: rel 1e-6
    s["linear_tunings"]["best_closed_form"] = "h2"
    comparisons = check_summary(s)
    assert moved(comparisons) == [name, "linear_tunings.best_closed_form"]
    line = next(c.line() for c in comparisons if c.name == name)
    assert line.startswith("MOVED sweep.optimum_settling_time: expected") and "rel 1e-06" in line
    assert (
        "2 of" in selfcheck.check_lines(comparisons)[-1]
        and name in (selfcheck.check_lines(comparisons)[-1])
    )


def _ref(value, rel=None, abs_=None) -> Reference:
    return Reference("x.y", value, "s", "t", rel, abs_, None)


@pytest.mark.parametrize(
    ("ref", "got", "ok"),
    [
        (_ref(1.0, abs_=0.5), 1.5, True),  # the edge is inside
        (_ref(1.0, abs_=0.5), 1.5000001, False),
        (_ref(1.0, abs_=0.5), 0.5, True),
        (_ref(2.0, rel=0.25), 2.5, True),
        (_ref(2.0, rel=0.25), 2.51, False),
        (_ref(-2.0, rel=0.25), -1.5, True),  # relative to |value|
        (_ref(0.0, rel=0.25, abs_=0.125), 0.125, True),  # the larger of the two
        (_ref(1.0, rel=1e-6), math.nan, False),
        (_ref(1.0, rel=1e-6), None, False),
        (_ref(1.0, rel=1e-6), "1.0", False),
        (_ref(True), True, True),
        (_ref(True), 1, False),  # a flag is not a count
        (_ref(248), 248, True),
        (_ref(248), 249, False),
        (_ref("max_decay"), "h2", False),
        (_ref([0.375, -0.375], rel=1e-9), [0.375, -0.375], True),
        (_ref([0.375, -0.375], rel=1e-9), (0.375, -0.35), False),
        (_ref([0.375, -0.375], rel=1e-9), [0.375], False),
    ],
)
def test_tolerance_edges(ref, got, ok):
    c = compare(ref, got)
    assert c.ok is ok
    assert (c.note == "") is ok


def test_a_missing_number_is_moved_and_an_unknown_name_refused():
    comparisons = check_summary({})
    assert len(moved(comparisons)) == len(comparisons)
    assert comparisons[0].note == "missing from the summary"
    with pytest.raises(ConfigError, match="sweep.nope"):
        check_summary({}, names=["sweep.nope"])
    assert lookup({"a": {"b": 1}}, "a.b") == 1 and lookup({"a": 1}, "a.b") is None


def test_a_bad_references_file_is_refused(tmp_path):
    data = selfcheck.read_references()
    bad = copy.deepcopy(data)
    bad["numbers"][1]["tolerance"] = "loose"
    (tmp_path / "a.json").write_text(json.dumps(bad))
    with pytest.raises(ConfigError, match=bad["numbers"][1]["name"]):
        load_references(tmp_path / "a.json")
    bad = copy.deepcopy(data)
    bad["numbers"].append(bad["numbers"][0])
    (tmp_path / "b.json").write_text(json.dumps(bad))
    with pytest.raises(ConfigError, match="stored twice"):
        load_references(tmp_path / "b.json")


def test_write_refreshes_values_and_lists_the_printed_digits(tmp_path):
    path = tmp_path / "refs.json"
    path.write_text(references_path().read_text())
    s = summary_of(load_references())
    s["sweep"]["no_tmd_settling_time"] += 0.5
    s["sweep"]["optimum_settling_time"] *= 1 + 1e-9  # printed digits unchanged
    changes = selfcheck.write_references(s, path)
    assert changes == [f"sweep.no_tmd_settling_time: 164.17 -> "
                       f"{s['sweep']['no_tmd_settling_time']:.2f}"]  # fmt: skip
    assert moved(check_summary(s, load_references(path))) == []
    data = json.loads(path.read_text())
    assert data["tolerances"] == selfcheck.read_references()["tolerances"]


def test_only_the_builtin_configuration_is_checked():
    selfcheck.require_builtin(load_config())
    with pytest.raises(ConfigError, match=r"^--set: .*tmd\.mass"):
        selfcheck.require_builtin(load_config(None, ["tmd.mass=0.06"]), "--set")


@pytest.fixture
def fake_reproduce(monkeypatch, tmp_path):
    """``reproduce`` returning the references' summary (with ``changes`` applied)."""
    calls = []
    changes: dict = {}

    def reproduce(cfg, out_dir, **kw):
        calls.append(kw)
        s = summary_of(load_references())
        for name, v in changes.items():
            *parents, last = name.split(".")
            d = s
            for p in parents:
                d = d[p]
            d[last] = v
        s.update(report=[str(tmp_path / "report.md"), str(tmp_path / "report.html")],
                 elapsed_s=1.0, compile_s=0.0, beyond=None)  # fmt: skip
        return s

    monkeypatch.setattr("cdpr_tmd.workflows.paper.reproduce", reproduce)
    return calls, changes


def test_cli_check_passes(fake_reproduce, tmp_path, capsys):
    calls, _ = fake_reproduce
    assert main(["reproduce", "--check", "--paper-only", "--out", str(tmp_path)]) == 0
    assert calls[0]["paper_only"] is True
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("reproduce: done")
    assert out[-1].startswith("self-check: all ")
    assert sum(line.startswith("ok    ") for line in out) == len(load_references())


def test_cli_check_names_what_moved(fake_reproduce, tmp_path, capsys):
    _, changes = fake_reproduce
    changes["paper_tmd_at_centre.settling_time"] = 9.6
    assert main(["reproduce", "--check", "--out", str(tmp_path)]) == 1
    cap = capsys.readouterr()
    assert "MOVED paper_tmd_at_centre.settling_time: expected" in cap.out
    assert cap.err.strip() == (
        "cdpr-tmd: self-check: 1 number(s) moved: paper_tmd_at_centre.settling_time"
    )
    assert main(["reproduce", "--check", "--json", "--out", str(tmp_path)]) == 1
    j = json.loads(capsys.readouterr().out)
    assert j["ok"] is False and j["moved"] == ["paper_tmd_at_centre.settling_time"]
    assert len(j["comparisons"]) == j["n_numbers"] == len(load_references())


def test_cli_check_refuses_another_configuration(fake_reproduce, tmp_path, capsys):
    calls, _ = fake_reproduce
    cfg = tmp_path / "c.toml"
    cfg.write_text("[tmd]\nmass = 0.06\n")
    assert main(["reproduce", str(cfg), "--check", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("cdpr-tmd: error: CONFIG: ") and "tmd.mass" in err
    assert main(["reproduce", "--check", "--set", "tmd.mass=0.06", "--out", str(tmp_path)]) == 2
    assert capsys.readouterr().err.startswith("cdpr-tmd: error: --set: ")
    assert calls == []  # refused before any work


def test_the_module_compares_a_saved_summary_and_refuses_bad_input(tmp_path, capsys):
    s = summary_of(load_references())
    (tmp_path / "s.json").write_text(json.dumps(s))
    assert selfcheck.main(["--summary", str(tmp_path / "s.json")]) == 0
    assert capsys.readouterr().out.splitlines()[-1].startswith("self-check: all ")
    s["sweep"]["n_not_settled"] = 1
    (tmp_path / "s.json").write_text(json.dumps(s))
    assert selfcheck.main(["--summary", str(tmp_path / "s.json")]) == 1
    assert "MOVED sweep.n_not_settled" in capsys.readouterr().out
    (tmp_path / "bad.json").write_text("{")
    assert selfcheck.main(["--summary", str(tmp_path / "bad.json")]) == 2
    assert capsys.readouterr().err.startswith("selfcheck: error: --summary: ")
    (tmp_path / "refs.json").write_text(references_path().read_text())
    del s["workspace"]
    (tmp_path / "s.json").write_text(json.dumps(s))
    args = [
        "--write",
        "--summary",
        str(tmp_path / "s.json"),
        "--file",
        str(tmp_path / "refs.json"),
    ]
    assert selfcheck.main(args) == 2
    assert "workspace.reduction_mean_rest_percent: is missing" in capsys.readouterr().err
    assert (tmp_path / "refs.json").read_text() == references_path().read_text()  # untouched
