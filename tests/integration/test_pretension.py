"""The pretension study (``cdpr-tmd pretension``) on a reduced grid: its file, figure
and report, the physics it shows, reuse of its results, and its errors."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from cdpr_tmd.catalog import RunContext
from cdpr_tmd.cli.main import main
from cdpr_tmd.config import load_config
from cdpr_tmd.workflows.driver import run_study

SMALL = [
    "pretension.min=20", "pretension.max=200", "pretension.n=3",
    "pretension.search_points=3", "pretension.search_rounds=2",
]  # fmt: skip


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("pretension")
    cfg = load_config(None, SMALL)
    return cfg, out, run_study("pretension", cfg, RunContext(Path(out), quiet=True))


@pytest.mark.slow
def test_files_and_counts(study):
    cfg, out, s = study
    assert s["n_simulations"] == s["n_computed"] == 3 * (3 + 2 * 3 * 3)
    assert (out / "pretension.nc").is_file() and (out / "pretension.md").is_file()
    assert any(f.endswith("pretension.png") for f in s["figures"])
    with xr.open_dataset(out / "pretension.nc", engine="h5netcdf") as ds:
        assert list(ds["pretension"].values) == [20.0, 110.0, 200.0]
        assert ds.attrs["study"] == "pretension"
    md = (out / "pretension.md").read_text(encoding="utf-8")
    assert "Cable pretension against a TMD" in md and "| 110 |" in md


@pytest.mark.slow
def test_physics(study):
    """Without a TMD the decay rate is the air damping's, b_r / (2 m_e), whatever the
    stiffness: at the highest pretension (nearly linear cables at this impulse) the
    settling time is the envelope's time to fall to the band, 2 m_e ln(1 / band) / b_r,
    within 1 %.  Cable tensions: the static sum is n_cables x pt and the response's
    peak tension exceeds the static one.  The re-optimised TMD settles faster than none."""
    cfg, _, s = study
    m_e, b_r, band = (
        cfg["robot"]["platform_mass"],
        cfg["robot"]["air_damping"],
        cfg["settling"]["band"],
    )
    envelope = 2 * m_e * math.log(1 / band) / b_r
    top = s["rows"][-1]
    assert top["settling_time_no_tmd"] == pytest.approx(envelope, rel=0.01)
    for r in s["rows"]:
        assert r["static_tension_sum"] == pytest.approx(4 * r["pretension"])
        assert r["peak_tension_no_tmd"] > r["pretension"]
        assert r["settling_time_optimum"] < r["settling_time_no_tmd"]
    f = [r["natural_frequency_hz"] for r in s["rows"]]
    assert np.all(np.diff(f) > 0)  # stiffer with pretension


@pytest.mark.slow
def test_reuse_and_cli_json(study, capsys):
    cfg, out, s = study
    sets = [a for kv in SMALL for a in ("--set", kv)]
    assert main(["pretension", *sets, "--out", str(out), "--json", "--quiet"]) == 0
    j = json.loads(capsys.readouterr().out)
    assert j["n_computed"] == 0  # reused
    assert j["rows"] == s["rows"]


@pytest.mark.parametrize(
    "bad, key",
    [("pretension.max=5", "pretension.max"), ("pretension.n=0", "pretension.n"),
     ("pretension.min=-1", "pretension.min")],
)  # fmt: skip
def test_bad_input_exits_2_naming_the_key(tmp_path, capsys, bad, key):
    sets = [a for kv in [*SMALL, bad] for a in ("--set", kv)]
    assert main(["pretension", *sets, "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert key in err and "Traceback" not in err


@pytest.mark.slow
def test_reoptimised_tmd_is_never_slower_than_the_configured_one():
    """Issue 15, class 5: at 1 uN the platform is nearly free (k_e ~ 1e-5 N/m), the box
    around the closed forms misses every useful design, and the configured TMD settled
    sooner than the "re-optimised" one.  The configured TMD is now a candidate."""
    from cdpr_tmd import Case
    from cdpr_tmd.studies.pretension import run_pretension_study

    ds = run_pretension_study(Case.paper(), [1e-6, 60.0], points=3, rounds=2)
    t_cfg, t_opt = ds["settling_time_tmd"].values, ds["settling_time_optimum"].values
    assert np.isfinite(t_cfg[0])
    assert np.all(t_opt <= t_cfg * (1 + 1e-12))
