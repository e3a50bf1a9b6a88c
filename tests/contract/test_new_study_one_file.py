"""Adding a study is one new file in ``cdpr_tmd/catalog/`` and no edit anywhere else: a
study written into a temporary folder that the registry also searches becomes a CLI
command (with the cluster options), writes a results file that verifies against its
declared schema, is reused, redraws with ``plot`` and writes its Markdown section, as
``test_new_model_one_file`` does for models."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

import cdpr_tmd.catalog as catalog
from cdpr_tmd.cli.main import main

MODULE = "impulse_scan_test_study"

SOURCE = '''
"""A study written outside the package: the settling time at three impulses."""

import dataclasses

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr

from cdpr_tmd._util import utc_now
from cdpr_tmd.catalog.spec import Study
from cdpr_tmd.studies.runner import study_key
from cdpr_tmd.studies.store import Schema, provenance


@dataclasses.dataclass(frozen=True)
class Settings:
    case: object
    impulses: tuple
    toml: str


def settings(r):
    return Settings(r.case, (0.5, 1.0, 2.0), r.toml)


def key(s):
    return study_key("impulse_scan", s.toml, repr(s.case), np.asarray(s.impulses))


def compute(s, backend, progress):
    cases = [s.case.replace(excitation=dataclasses.replace(s.case.excitation, impulse=j))
             for j in s.impulses]
    res = backend(cases, progress=progress)
    return xr.Dataset(
        {"settling_time": ("impulse", res.settling_time, {"units": "s"})},
        coords={"impulse": ("impulse", np.asarray(s.impulses), {"units": "N s"})},
        attrs={**provenance("impulse_scan", key(s), s.toml, utc_now()),
               "n_simulations": len(cases)},
    )


def figures(ds):
    fig, ax = plt.subplots()
    ax.plot(ds["impulse"].values, ds["settling_time"].values, "o-")
    ax.set_xlabel("impulse (N s)")
    ax.set_ylabel("settling time (s)")
    return {"impulse_scan": fig}


STUDY = Study(
    name="impulse_scan",
    title="cdpr-tmd: settling time against the impulse",
    help="settling time at three impulses",
    docs="docs/none.md",
    settings=settings,
    size=lambda s: len(s.impulses),
    size_keys="excitation.impulse",
    key=key,
    compute=compute,
    summarise=lambda s, ds: {"settling_time": [float(v) for v in ds["settling_time"].values]},
    schema=Schema({"settling_time": ("impulse",), "impulse": ("impulse",)}, ("n_simulations",)),
    figures=figures,
    report=lambda s: [("h2", "Impulse scan"), ("p", f"settling times {s['settling_time']}")],
    lines=lambda s: [f"  {t:.4g} s" for t in s["settling_time"]],
    in_reproduce=False,
)
'''


@pytest.fixture
def new_study(tmp_path, monkeypatch):
    """The registry with one more study file, in a temporary folder; restored after."""
    folder = tmp_path / "catalog"
    folder.mkdir()
    (folder / f"{MODULE}.py").write_text(SOURCE, encoding="utf-8")
    monkeypatch.setattr(catalog, "__path__", [*catalog.__path__, str(folder)])
    monkeypatch.setattr(catalog, "_REGISTRY", {})
    before = set(sys.modules)
    try:
        yield tmp_path
    finally:
        for name in set(sys.modules) - before:
            if MODULE in name:
                del sys.modules[name]


@pytest.mark.slow
def test_a_new_study_file_is_a_new_command(new_study, capsys):
    out = new_study / "out"
    assert "impulse_scan" in catalog.studies()
    argv = ["impulse_scan", "--out", str(out), "--quiet", "--json"]
    assert main(argv) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["n_computed"] == 3 and len(s["settling_time"]) == 3
    times = s["settling_time"]
    assert all(t > 0 for t in times)
    ds = catalog.open_results(out / "impulse_scan.nc", "impulse_scan")
    assert list(ds["settling_time"].values) == times
    assert main(argv) == 0 and json.loads(capsys.readouterr().out)["n_computed"] == 0
    assert main(["plot", str(out / "impulse_scan.nc"), "--json"]) == 0
    assert [Path(p).name for p in json.loads(capsys.readouterr().out)["figures"]] == [
        "impulse_scan.png",
        "impulse_scan.svg",
    ]
    md = (out / "impulse_scan.md").read_text(encoding="utf-8")
    assert md.startswith("# cdpr-tmd: settling time against the impulse")
    # the cluster options come with every declared study's command
    assert main([*argv, "--chunk-size", "0"]) == 2
    assert "--chunk-size" in capsys.readouterr().err
    # not one of reproduce's studies (in_reproduce=False)
    from cdpr_tmd.workflows.beyond import beyond

    assert "impulse_scan" not in beyond()
