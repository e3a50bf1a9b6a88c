"""``cdpr-tmd adaptive`` on a reduced grid: the schedules replayed through ``simulate``
give the study's settling times exactly, the passive designs are feasible schedules (so
the scheduled worst case is no worse), the JSON shape, bad keys."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cdpr_tmd.catalog import RunContext, open_results
from cdpr_tmd.cli.main import main
from cdpr_tmd.config import load_config
from cdpr_tmd.model.schedule import read_schedule
from cdpr_tmd.studies.adaptive import DESIGNS, rule_design
from cdpr_tmd.workflows.driver import run_study

SMALL = ["adaptive.nx=3", "adaptive.ny=2", "adaptive.global_points=3", "adaptive.starts=2",
         "adaptive.points=3", "adaptive.rounds=2",
         "optimize.nx=2", "optimize.ny=2", "optimize.popsize=4", "optimize.generations=1",
         "optimize.polish_rounds=1", "optimize.polish_points=2", "optimize.candidates=1"]  # fmt: skip


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("adaptive")
    cfg = load_config(overrides=SMALL)
    s = run_study("adaptive", cfg, RunContext(Path(out), quiet=True))
    return cfg, s, open_results(s["file"], "adaptive")


def _simulate(capsys, sets):
    assert main(["simulate", "--json", *[a for v in sets for a in ("--set", v)]]) == 0
    return json.loads(capsys.readouterr().out)["settling_time"]


@pytest.mark.slow
def test_schedule_replayed_through_simulate_is_exact(study, capsys):
    _, s, ds = study
    sched = read_schedule(s["schedule_file"])
    d = DESIGNS.index("scheduled_optimum")
    for j, y in enumerate(ds["y"].values):
        for i, x in enumerate(ds["x"].values):
            k, b = float(ds["stiffness"].values[d, j, i]), float(ds["damping"].values[d, j, i])
            assert sched.values["stiffness"][j, i] == k and sched.values["damping"][j, i] == b
            want = ds["settling_time"].values[d, j, i]
            pose = [f"pose.x={float(x)!r}", f"pose.y={float(y)!r}"]
            assert _simulate(capsys, [*pose, f"tmd.stiffness={k!r}", f"tmd.damping={b!r}"]) == want
            # The CSV file itself, through tmd.schedule, at a grid node: the same.
            if (i + j) % 2 == 0:
                assert _simulate(capsys, [*pose, f'tmd.schedule="{s["schedule_file"]}"']) == want


@pytest.mark.slow
def test_passive_designs_are_feasible_schedules(study):
    _, s, ds = study
    t = ds["settling_time"]
    opt = t.sel(design="scheduled_optimum").values
    assert np.isfinite(opt).all()
    for passive in ("centre_tuned", "workspace_robust"):
        p = t.sel(design=passive).values
        assert np.all(opt <= np.where(np.isfinite(p), p, np.inf))  # pose by pose
    worst = {d["name"]: d["worst"] for d in s["designs"]}
    assert worst["scheduled_optimum"] <= min(worst["centre_tuned"], worst["workspace_robust"])
    # Passive designs are the same TMD at every pose.
    for passive in ("centre_tuned", "workspace_robust"):
        k = ds["stiffness"].sel(design=passive).values
        assert np.all(k == k.flat[0])


@pytest.mark.slow
def test_rule_is_the_closed_form_at_the_local_frequency(study):
    from cdpr_tmd.model.tunings import den_hartog_tuning

    cfg, _, ds = study
    from cdpr_tmd.config import case_from_config

    case = case_from_config(cfg)
    d = DESIGNS.index("scheduled_rule")
    for j, y in enumerate(ds["y"].values):
        for i, x in enumerate(ds["x"].values):
            c = case.at_pose(float(x), float(y))
            k_e = c.platform_mass * c.natural_frequency() ** 2
            t = den_hartog_tuning(c.platform_mass, k_e, c.tmd.mass)
            assert ds["stiffness"].values[d, j, i] == pytest.approx(t.stiffness, rel=1e-9)
            assert (ds["stiffness"].values[d, j, i], ds["damping"].values[d, j, i]) == rule_design(
                c, "den_hartog"
            )


@pytest.mark.slow
def test_json_shape_and_em_schedule(study, tmp_path, capsys):
    _, s, ds = study
    assert [d["name"] for d in s["designs"]] == list(DESIGNS)
    for d in s["designs"]:
        assert {"name", "worst", "mean", "pose_of_worst"} <= set(d)
    assert Path(s["schedule_file"]).name == "adaptive_schedule.csv"
    em = read_schedule(s["schedule_em_file"])
    np.testing.assert_array_equal(em.values["load_resistance"], ds["load_resistance"].values)
    # The command prints the same summary, reusing the file.
    out = Path(s["file"]).parent
    assert (
        main(["adaptive", "--json", "--out", str(out), *[a for v in SMALL for a in ("--set", v)]])
        == 0
    )
    printed = json.loads(capsys.readouterr().out)
    assert printed["n_computed"] == 0 and printed["designs"] == s["designs"]
    assert printed["schedule_file"] == s["schedule_file"]


@pytest.mark.parametrize(
    ("sets", "key"),
    [
        (
            ["adaptive.load_resistance_min=10", "adaptive.load_resistance_max=1"],
            "adaptive.load_resistance_min",
        ),
        (["adaptive.points=1"], "adaptive.points"),
        (["adaptive.rule=nope"], "adaptive.rule"),
        (["adaptive.nx=1"], "adaptive.nx"),
        (["adaptive.global_points=1"], "adaptive.global_points"),
        (["adaptive.starts=0"], "adaptive.starts"),
        (["model.kind=linear"], "model.kind"),
    ],
)
def test_bad_input_exit_2_naming_the_key(tmp_path, capsys, sets, key):
    args = ["adaptive", "--out", str(tmp_path), *[a for v in sets for a in ("--set", v)]]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and key in err[0]
    assert not (tmp_path / "adaptive.nc").exists()


@pytest.mark.slow
def test_comparison_rows_replay_and_power(study):
    from cdpr_tmd.config import case_from_config
    from cdpr_tmd.numerics.engine import simulate
    from cdpr_tmd.studies.adaptive import CONTROLLED, controlled_case

    cfg, s, ds = study
    rows = {c["name"]: c for c in s["comparison"]}
    assert set(rows) == {"centre_tuned", "workspace_robust", "scheduled_optimum",
                         "scheduled_rule", *CONTROLLED}  # fmt: skip
    centre = [ds.attrs["mass"], *(ds["stiffness"].sel(design="centre_tuned").values.flat[0],
                                   ds["damping"].sel(design="centre_tuned").values.flat[0])]  # fmt: skip
    case = case_from_config(cfg)
    x, y = float(ds["x"].values[-1]), float(ds["y"].values[0])
    for q, kind in enumerate(CONTROLLED):
        c = controlled_case(case, np.array(centre), kind).at_pose(x, y)
        assert c.system_kind == f"nonlinear_{kind}"
        want = ds["controlled_settling_time"].values[q, 0, -1]
        assert simulate(c).settling_time == want
        power = rows[kind]["power_W"]
        assert all(p is None or p > 0.0 for p in power)
        # The power at the configured pose: its run's energy account over its settling time
        # (run through the study's backend, the same numbers as simulate).
        r = simulate(controlled_case(case, np.array(centre), kind))
        assert power[0] == r.final_state[4] / r.settling_time
    for name in ("centre_tuned", "scheduled_optimum"):
        assert rows[name]["power_W"] == [0.0, 0.0]


@pytest.mark.slow
def test_scheduled_optimum_is_no_worse_than_any_design_at_its_pose(study):
    """At every pose, the scheduled optimum's settling time is no longer than that of
    any other design's values there, each simulated as a mechanical TMD at the pose
    (the electromagnetic schedule as its equivalent viscous TMD)."""
    from cdpr_tmd.config import case_from_config
    from cdpr_tmd.numerics.engine import simulate_batch

    cfg, _, ds = study
    case = case_from_config(cfg)
    m = float(ds.attrs["mass"])
    opt = ds["settling_time"].sel(design="scheduled_optimum").values
    others = [d for d in DESIGNS if d != "scheduled_optimum"]
    cases = []
    for d in others:
        k, b = ds["stiffness"].sel(design=d).values, ds["damping"].sel(design=d).values
        for j, y in enumerate(ds["y"].values):
            for i, x in enumerate(ds["x"].values):
                c = case.at_pose(float(x), float(y))
                cases.append(c.with_tmd(m, float(k[j, i]), float(b[j, i])))
    t = simulate_batch(cases).settling_time.reshape(len(others), *opt.shape)
    assert np.isfinite(opt).all()
    assert np.all(opt[None] <= np.where(np.isfinite(t), t, np.inf))
    # The mechanical designs' own times are those values' times exactly.
    for q, d in enumerate(others[:-1]):
        np.testing.assert_array_equal(t[q], ds["settling_time"].sel(design=d).values)


@pytest.mark.slow
def test_power_runs_go_through_the_backend(study, monkeypatch):
    """The comparison's power runs are batches of the study's backend (so the cluster
    options reach them), not direct simulate calls."""
    import cdpr_tmd.numerics.engine as engine
    from cdpr_tmd.config import case_from_config
    from cdpr_tmd.studies.adaptive import controlled_designs
    from cdpr_tmd.studies.runner import LOCAL

    cfg, _, ds = study
    case = case_from_config(cfg)
    centre = np.array([ds.attrs["mass"], ds["stiffness"].sel(design="centre_tuned").values.flat[0],
                       ds["damping"].sel(design="centre_tuned").values.flat[0]])  # fmt: skip
    grid = [case.at_pose(float(x), float(y)) for y in ds["y"].values for x in ds["x"].values]
    sizes = []

    def backend(cases, progress=None):
        sizes.append(len(cases))
        return LOCAL(cases, progress=progress)

    def refuse(*a, **k):
        raise AssertionError("simulate called around the backend")

    monkeypatch.setattr(engine, "simulate", refuse)
    t, power, n = controlled_designs(case, centre, grid, 1000.0, backend, None)
    assert sizes == [2 * len(grid), 4] and n == sum(sizes)
    np.testing.assert_array_equal(power, ds["controlled_power"].values)
    np.testing.assert_array_equal(t.reshape(ds["controlled_settling_time"].shape),
                                  ds["controlled_settling_time"].values)  # fmt: skip
