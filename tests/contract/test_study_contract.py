"""The contract every declared study (:mod:`cdpr_tmd.catalog`) keeps, run over each on
its declared tiny grid (``Study.tiny``), from the command line: it runs and writes
``<name>.nc`` that verifies against its schema, a second run reuses it (0 simulations
computed), ``plot`` redraws its figures from the file alone, ``--json`` is valid JSON
with the driver's fields, its report section renders (in ``<name>.md``), and a bad key
of its ``[<name>]`` table is refused with exit status 2 naming the key.

Runs one tiny study each (seconds; the first compiles the models' kernels).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from cdpr_tmd.catalog import get_study, open_results, studies
from cdpr_tmd.cli.main import main
from cdpr_tmd.config.keys import KEYS
from cdpr_tmd.output.report import markdown
from cdpr_tmd.workflows.driver import section

NAMES = sorted(studies())
#: The one-file studies (the driver runs them) and those that run themselves
#: (``Study.run``: several files, or a file only with ``--out``).
ONE_FILE = [n for n in NAMES if get_study(n).run is None]
RUN_HOOK = [n for n in NAMES if get_study(n).run is not None]


@pytest.fixture
def kinds(monkeypatch) -> set[str]:
    """The model kinds whose kernels the engine is asked for while the test runs."""
    from cdpr_tmd.numerics import engine

    asked: set[str] = set()
    real = engine.kernel_module

    def recording(kind):
        asked.add(kind)
        return real(kind)

    monkeypatch.setattr(engine, "kernel_module", recording)
    return asked


def _declared_kernels_are_true(name: str, asked: set[str]) -> None:
    """``Study.kernels`` (what ``reproduce`` orders its processes by) is what the run
    used besides the paper's model."""
    assert asked - {"nonlinear"} == set(get_study(name).kernels), (name, sorted(asked))


def _run(capsys, name: str, out: Path, *extra: str) -> tuple[int, dict]:
    study = get_study(name)
    sets = [a for s in study.tiny for a in ("--set", s)]
    code = main([name, "--out", str(out), "--quiet", "--json", *sets, *extra])
    captured = capsys.readouterr()
    return code, (json.loads(captured.out) if code == 0 else {"err": captured.err})


def test_the_registry_finds_the_studies():
    assert {"electromagnetic", "platform3dof", "pretension", "tmds"} <= set(NAMES)
    assert {"figures", "linear", "calibrate", "optimize"} <= set(RUN_HOOK)
    for name in NAMES:
        s = get_study(name)
        assert s.name == name and s.file_name == f"{name}.nc"
        assert Path(__file__).resolve().parents[2].joinpath(s.docs).is_file(), s.docs


@pytest.mark.slow
@pytest.mark.parametrize("name", ONE_FILE)
def test_study_contract(name, tmp_path, capsys, kinds):
    study = get_study(name)
    out = tmp_path / "run"
    code, s = _run(capsys, name, out)
    assert code == 0, s
    _declared_kernels_are_true(name, kinds)
    assert s["file"] == str(out / study.file_name)
    assert 0 < s["n_computed"] == s["n_simulations"]
    assert s["elapsed_s"] >= 0 and s["report"] == str(out / f"{name}.md")
    ds = open_results(s["file"], name)  # checksum, provenance and the declared schema
    assert ds.attrs["study"] == name
    for var, dims in study.schema.variables.items():
        assert tuple(ds[var].dims) == dims
    # reused: the same numbers, nothing computed
    code, again = _run(capsys, name, out)
    assert code == 0 and again["n_computed"] == 0
    varies = ("n_computed", "n_reused", "elapsed_s")
    assert {k: v for k, v in again.items() if k not in varies} == {
        k: v for k, v in s.items() if k not in varies
    }
    # the figures again, from the file alone
    redrawn = tmp_path / "plot"
    assert main(["plot", s["file"], "--out", str(redrawn), "--json"]) == 0
    paths = json.loads(capsys.readouterr().out)["figures"]
    assert paths and {Path(p).name for p in paths} == {Path(p).name for p in s["figures"]}
    assert all(Path(p).stat().st_size > 0 for p in paths)
    # the report section, in <name>.md and renderable on its own
    md = Path(s["report"]).read_text(encoding="utf-8")
    assert md.startswith(f"# {study.title}") and study.docs in md
    assert markdown(section(study, s)).strip() in md


@pytest.mark.slow
@pytest.mark.parametrize("name", RUN_HOOK)
def test_self_running_study_contract(name, tmp_path, capsys, kinds):
    """A study that runs itself keeps the same contract for every file it writes: each
    verifies against its declared schema, a rerun reuses what it reuses (0 computed),
    ``plot`` redraws each, ``--json`` is valid, its report section renders, and it
    declares the kernels it runs."""
    study = get_study(name)
    out = tmp_path / "run"
    code, s = _run(capsys, name, out)
    assert code == 0, s
    _declared_kernels_are_true(name, kinds)
    written = [f for f in study.files if (out / f"{f.study}.nc").is_file()]
    assert written, f"{name} wrote none of {[f.study for f in study.files]}"
    for f in written:
        ds = open_results(out / f"{f.study}.nc", f.study)
        for var, dims in f.schema.variables.items():
            assert tuple(ds[var].dims) == dims
        redrawn = tmp_path / f"plot_{f.study}"
        assert main(["plot", str(out / f"{f.study}.nc"), "--out", str(redrawn), "--json"]) == 0
        paths = json.loads(capsys.readouterr().out)["figures"]
        assert paths and all(Path(p).stat().st_size > 0 for p in paths)
        assert {Path(p).name for p in paths} <= {Path(p).name for p in s["figures"]}
    if "n_computed" in s:  # it reuses its file: nothing computed the second time
        code, again = _run(capsys, name, out)
        assert code == 0 and again["n_computed"] == 0
    assert markdown(section(study, s)).strip()
    assert study.lines(s)


def _out_of_range(name: str) -> tuple[str, str] | None:
    """A ``--set`` value above the range of the first bounded numeric key of
    ``[name]``, and the key."""
    for k, key in KEYS.items():
        if k.startswith(f"{name}.") and getattr(key, "hi", None) is not None:
            hi = key.hi
            if isinstance(hi, (int, float)) and math.isfinite(hi):
                return f"{k}={hi * 10 + 1:g}", k
    return None


@pytest.mark.parametrize("name", NAMES)
def test_study_refuses_a_bad_key_naming_it(name, tmp_path, capsys):
    bad = _out_of_range(name)
    if bad is None:
        pytest.skip(f"[{name}] has no bounded numeric key")
    code, s = _run(capsys, name, tmp_path / "x", "--set", bad[0])
    assert code == 2 and bad[1] in s["err"] and "Traceback" not in s["err"]
    assert not (tmp_path / "x").exists()
