"""Several TMDs on the platform (``[[tmd]]``, models ``nonlinear_<n>tmd``;
``docs/several_tmds.md``): equivalence with one TMD, SciPy agreement and energy with
TMDs that differ, and the configuration's ``[[tmd]]`` array."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cdpr_tmd import Case, LinearLaw, Solver
from cdpr_tmd.config import config_to_toml, load_case, load_config
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.model.case import MAX_TMDS
from cdpr_tmd.model.params import TMD
from cdpr_tmd.model.systems import get_system
from cdpr_tmd.numerics.engine import simulate

TIGHT = dict(rtol=1e-11, atol=1e-13, max_steps=10_000_000)


def tight(case: Case, t_max: float) -> Case:
    return case.replace(solver=Solver(t_max=t_max, **TIGHT))


def split(t: TMD, n: int) -> list[TMD]:
    """``n`` identical TMDs with 1/n of the mass, stiffness and damping of ``t``."""
    part = dataclasses.replace(
        t, mass=t.mass / n, stiffness=t.stiffness / n, damping=t.damping / n
    )
    return [part] * n


@pytest.mark.slow
@pytest.mark.parametrize("n", [2, 3])
@pytest.mark.parametrize("pose", [(0.0, 0.0), (0.2, -0.15)], ids=["centre", "off_centre"])
def test_identical_tmds_splitting_one_give_its_response(n, pose):
    one = tight(Case.paper().at_pose(*pose), 12.0)
    many = one.with_tmds(split(one.tmd, n))
    assert many.system_kind == f"nonlinear_{n}tmd"
    assert many.mass_ratio == pytest.approx(one.mass_ratio, rel=1e-15)
    t = np.linspace(0.0, 12.0, 2401)
    r1 = simulate(one, t_eval=t)
    a = r1.trajectory
    rn = simulate(many, t_eval=t)
    b = rn.trajectory
    for name in ("z1", "v1"):
        scale = float(np.max(np.abs(getattr(a, name))))
        err = float(np.max(np.abs(getattr(a, name) - getattr(b, name))))
        assert err <= 1e-9 * scale, f"{name}: {err / scale:.3g} of its max"
    # Each of the n TMDs moves as the single one does.
    for j in range(n):
        err = float(np.max(np.abs(b.y[:, 2 + 2 * j] - a.z2)))
        assert err <= 1e-9 * float(np.max(np.abs(a.z2)))
    assert r1.settled and rn.settled
    assert rn.settling_time == pytest.approx(r1.settling_time, abs=1e-8)


@pytest.mark.slow
def test_one_tmd_on_a_two_slot_model_is_the_paper_model():
    one = tight(Case.paper(), 12.0)
    slot = one.replace(model="nonlinear_2tmd")
    r1 = simulate(one)
    r2 = simulate(slot)
    assert r2.settling_time == pytest.approx(r1.settling_time, abs=1e-8)
    r0 = simulate(one.without_tmd().replace(solver=Solver(t_max=400.0, **TIGHT)))
    r3 = simulate(slot.without_tmd().replace(solver=Solver(t_max=400.0, **TIGHT)))
    assert r3.settling_time == pytest.approx(r0.settling_time, abs=1e-7)


def different_tmds() -> list[TMD]:
    return [TMD(0.03, 9.0, 0.15), TMD(0.02, 7.5, 0.30), TMD(0.015, 4.0, 0.05)]


@pytest.mark.slow
@pytest.mark.parametrize("n", [2, 3])
def test_different_tmds_agree_with_scipy_dop853(n):
    case = tight(Case.paper().at_pose(-0.1, 0.25).with_tmds(different_tmds()[:n]), 3.0)
    s = get_system(case.system_kind)
    t = np.linspace(0.0, 3.0, 601)
    traj = simulate(case, t_eval=t).trajectory
    f = s.rhs_numpy(case)
    ref = solve_ivp(
        lambda tt, y: f(tt, y), (0.0, 3.0), np.asarray(s.pack(case).y0), method="DOP853",
        rtol=1e-12, atol=1e-14, t_eval=t,
    )  # fmt: skip
    assert ref.success
    for j, name in enumerate(s.states):
        scale = float(np.max(np.abs(ref.y[j])))
        assert scale > 0.0, f"{name} does not move"
        err = float(np.max(np.abs(traj.y[:, j] - ref.y[j])))
        assert err <= 1e-8 * scale, f"{name}: {err / scale:.3g}"


@pytest.mark.slow
def test_energy_with_different_tmds_never_rises_and_is_conserved_undamped():
    case = tight(Case.paper().with_tmds(different_tmds()), 10.0)
    s = get_system(case.system_kind)
    t = np.linspace(0.0, 10.0, 4001)
    res = simulate(case, t_eval=t)
    traj = res.trajectory
    energy = s.energy_numpy(case)
    e = np.array([energy(y) for y in traj.y])
    assert res.energy_initial == pytest.approx(e[0], rel=1e-12)
    assert np.max(np.diff(e)) <= 1e-9 * e[0]
    assert e[-1] < 0.5 * e[0]
    free = case.replace(air_damping=0.0, damping=LinearLaw.constant(0.0)).with_tmds(
        [dataclasses.replace(x, damping=0.0) for x in different_tmds()]
    )
    free = free.at_pose(0.1, -0.2)
    traj = simulate(free, t_eval=t).trajectory
    energy = s.energy_numpy(free)
    e = np.array([energy(y) for y in traj.y])
    assert np.max(np.abs(e - e[0])) <= 1e-8 * e[0]


def test_tmds_property_and_variants():
    c = Case.paper().with_tmds(different_tmds()[:2])
    assert c.tmds == tuple(different_tmds()[:2])
    assert c.mass_ratio == pytest.approx(0.05)
    assert c.without_tmd().tmds == ()
    assert c.without_tmd().system_kind == "nonlinear"
    assert Case.paper().with_tmds([]).tmds == ()
    d = c.describe()
    assert [t["mass"] for t in d["tmds"]] == [0.03, 0.02]


def test_case_refuses_what_several_tmds_cannot_be():
    base = Case.paper()
    with pytest.raises(ConfigError, match=r"tmd\[2\]\.kind"):
        base.with_tmds([TMD(), TMD(kind="electromagnetic")])
    with pytest.raises(ConfigError, match=r"tmd\[2\]\.enabled"):
        base.with_tmds([TMD(), TMD(enabled=False)])
    with pytest.raises(ConfigError, match=f"at most {MAX_TMDS}"):
        base.with_tmds([TMD()] * (MAX_TMDS + 1))
    with pytest.raises(ConfigError, match="model.kind"):
        base.replace(model="linear").with_tmds([TMD(), TMD()])
    with pytest.raises(ConfigError, match="model.kind"):
        base.replace(model="nonlinear_2tmd").with_tmds([TMD()] * 3)


TWO = """
[[tmd]]
mass = 0.03
stiffness = 9.0
[[tmd]]
mass = 0.02
stiffness = 7.5
damping = 0.3
"""


def test_config_array_of_tables(tmp_path):
    p = tmp_path / "two.toml"
    p.write_text(TWO)
    case = load_case(p)
    assert [t.mass for t in case.tmds] == [0.03, 0.02]
    # Keys an entry leaves out are the built-in [tmd]'s.
    assert case.tmds[0].damping == Case.paper().tmd.damping
    assert case.tmds[1].damping == 0.3
    # --set tmd.N.key changes TMD N; one past the last adds a TMD.
    c3 = load_case(p, ["tmd.2.mass=0.025", "tmd.3.stiffness=4.0"])
    assert [t.mass for t in c3.tmds] == [0.03, 0.025, 0.03]
    assert c3.tmds[2].stiffness == 4.0
    assert c3.system_kind == "nonlinear_3tmd"
    # From the built-in single [tmd], tmd.2.* adds a second.
    c2 = load_case(None, ["tmd.2.mass=0.01"])
    assert [t.mass for t in c2.tmds] == [0.057, 0.01]
    # The resolved configuration writes back as [[tmd]] and reads the same.
    text = config_to_toml(load_config(p))
    assert text.count("[[tmd]]") == 2
    q = tmp_path / "back.toml"
    q.write_text(text)
    assert load_case(q) == case
    # A disabled entry is left out.
    off = load_case(p, ["tmd.1.enabled=false"])
    assert [t.mass for t in off.tmds] == [0.02]


@pytest.mark.parametrize(
    ("text", "overrides", "key"),
    [
        ("[[tmd]]\nmass = -1\n[[tmd]]\n", [], r"tmd\[1\]\.mass"),
        ("[[tmd]]\n[[tmd]]\nmas = 1\n", [], r"tmd\[2\]\.mas"),
        ("[[tmd]]\n" * (MAX_TMDS + 1), [], r"^tmd: "),
        (TWO, ["tmd.mass=0.1"], r"tmd\.mass"),
        (TWO, ["tmd.4.mass=0.1"], r"tmd\.4\.mass"),
        (TWO, ["tmd.2.kind=electromagnetic"], r"tmd\[2\]\.kind"),
        (TWO, ["tmd.2.stiffness=-3"], r"tmd\.2\.stiffness"),
    ],
)
def test_config_errors_name_the_entry(tmp_path, text, overrides, key):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=key):
        load_case(p, overrides)


@pytest.mark.slow
def test_cli_simulate_with_two_tmds_and_a_bad_entry(tmp_path):
    p = tmp_path / "two.toml"
    p.write_text(TWO)
    run = [sys.executable, "-m", "cdpr_tmd", "simulate", str(p), "--json"]
    ok = subprocess.run(run, capture_output=True, text=True, timeout=300)
    assert ok.returncode == 0, ok.stderr
    assert '"tmds"' in ok.stdout
    bad = subprocess.run([*run, "--set", "tmd.2.mass=-1"], capture_output=True, text=True)
    assert bad.returncode == 2
    assert "tmd.2.mass" in bad.stderr and "Traceback" not in bad.stderr


def test_linear_tmds_with_one_tmd_is_the_two_dof_system():
    from cdpr_tmd.model.linear import linear_parameters, linear_tmds

    case = Case.paper().at_pose(0.1, -0.2)
    assert np.array_equal(linear_tmds(case).state_matrix(), linear_parameters(case).state_matrix())
    assert linear_tmds(case.without_tmd()).state_matrix().shape == (2, 2)


@pytest.mark.slow
@pytest.mark.parametrize("n", [2, 3])
def test_small_impulse_response_is_the_linear_closed_form(n):
    """At a small impulse the nonlinear cables are their linearisation: the engine's
    response with n different TMDs is the matrix exponential of the linear model."""
    from cdpr_tmd import Excitation
    from cdpr_tmd.model.linear import linear_tmds

    j = 1e-4
    case = tight(Case.paper().at_pose(0.2, -0.1), 4.0).with_tmds(different_tmds()[:n])
    case = case.replace(excitation=Excitation("impulse", j))
    t = np.linspace(0.0, 4.0, 401)
    traj = simulate(case, t_eval=t).trajectory
    exact = linear_tmds(case).impulse_response(t, j)
    for q in range(exact.shape[1]):
        scale = float(np.max(np.abs(exact[:, q])))
        err = float(np.max(np.abs(traj.y[:, q] - exact[:, q])))
        assert err <= 1e-7 * scale, f"state {q}: {err / scale:.3g} of its max"


def test_the_one_tmd_linear_analysis_refuses_several(capsys):
    from cdpr_tmd.cli.main import main
    from cdpr_tmd.model.linear import linear_parameters

    with pytest.raises(ConfigError, match="^tmd: "):
        linear_parameters(Case.paper().with_tmds(different_tmds()[:2]))
    assert main(["linear", "--set", "tmd.2.mass=0.02"]) == 2
    assert "tmd: " in capsys.readouterr().err
    assert main(["reproduce", "--out", "unused", "--set", "tmd.2.mass=0.02"]) == 2
    err = capsys.readouterr().err
    assert "tmd: reproduce is the paper's study of one TMD" in err and "Traceback" not in err


@pytest.mark.slow
def test_a_study_chunk_may_mix_models():
    """A study's chunk holds its no-TMD case beside TMD cases that run on another model
    (several TMDs, an electromagnetic TMD): each runs on its own kernel, in order."""
    from cdpr_tmd.numerics.engine import SplitBatch, pack_by_model, run_batch_rows
    from cdpr_tmd.numerics.status import O_SETTLING
    from cdpr_tmd.studies.runner import run_cases

    base = Case.paper()
    em = base.replace(tmd=dataclasses.replace(base.tmd, kind="electromagnetic", damping=0.005))
    cases = [base.without_tmd(), base.with_tmds(different_tmds()[:2]), em, base]
    batch = pack_by_model(cases)
    assert isinstance(batch, SplitBatch) and len(batch.parts) == 3
    rows = run_batch_rows(batch)
    one = [simulate(c).settling_time for c in cases]
    assert rows[:, O_SETTLING].tolist() == one
    raw, stats = run_cases(cases, key="mixed", chunk_size=3)
    assert np.array_equal(raw, rows) and stats.n_computed == 4


@pytest.mark.slow
def test_sweep_cli_with_two_tmds_and_with_an_electromagnetic_tmd(tmp_path, capsys):
    import json

    from cdpr_tmd.cli.main import main

    for extra in ("tmd.2.mass=0.02", "tmd.kind=electromagnetic"):
        out = tmp_path / extra.split("=")[0]
        args = ["sweep", "--quiet", "--json", "--out", str(out), "--set", "sweep.mass_step=0.03",
                "--set", "sweep.stiffness_step=5", "--set", extra]  # fmt: skip
        assert main(args) == 0, capsys.readouterr().err
        s = json.loads(capsys.readouterr().out)
        assert s["no_tmd_settling_time"] > 100.0 > s["optimum_settling_time"]
