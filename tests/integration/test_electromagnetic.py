"""The electromagnetic TMD (``tmd.kind = "electromagnetic"``, model ``nonlinear_em``,
``docs/electromagnetic.md``): its equivalence with the mechanical TMD, the energy
balance, passivity with friction and inductance, the limit L -> 0, friction's cost in
harvested energy, the keys, the command line and the study."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cdpr_tmd import Case, Solver
from cdpr_tmd.cli.main import main
from cdpr_tmd.config import load_case, load_config
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.model.electromagnetic import coil_current, energy_accounts
from cdpr_tmd.model.linear import linear_parameters
from cdpr_tmd.model.params import TMD
from cdpr_tmd.model.systems import get_system
from cdpr_tmd.numerics.engine import SETTLED, simulate, simulate_batch

EM = get_system("nonlinear_em")
TIGHT = Solver(t_max=200.0, rtol=1e-11, atol=1e-13, max_steps=50_000_000)


def em_case(**tmd) -> Case:
    """The paper's case with an electromagnetic TMD (defaults: K 2 N/A, R_c 4 ohm,
    R_l 10 ohm, parasitic b_a 0.005 N s/m), tight tolerances."""
    base = Case.paper()
    kw = dict(kind="electromagnetic", damping=0.005) | tmd
    return base.replace(tmd=dataclasses.replace(base.tmd, **kw), solver=TIGHT)


def mechanical_twin(case: Case) -> Case:
    """The mechanical TMD of the same mass and stiffness with b_a = b + K^2 / (R_c + R_l)."""
    t = case.tmd
    return case.replace(
        tmd=TMD(t.mass, t.stiffness, t.equivalent_damping, True), model="nonlinear"
    )


# -- selection and keys -------------------------------------------------------------------


def test_the_tmd_kind_selects_the_model():
    assert Case.paper().tmd.kind == "mechanical"
    assert Case.paper().system_kind == "nonlinear"
    assert em_case().system_kind == "nonlinear_em"
    assert em_case().without_tmd().system_kind == "nonlinear"
    # with_tmd keeps the electromagnetic fields
    c = em_case(load_resistance=33.0).with_tmd(mass=0.06)
    assert c.tmd.kind == "electromagnetic" and c.tmd.load_resistance == 33.0


@pytest.mark.parametrize(
    "key, value",
    [
        ("coil_resistance", -1.0),
        ("load_resistance", -0.5),
        ("force_constant", -2.0),
        ("inductance", -1e-3),
        ("friction", -0.1),
        ("friction_velocity", 0.0),
        ("kind", "magnetic"),
    ],
)
def test_a_bad_value_names_its_key(key, value):
    with pytest.raises(ConfigError) as info:
        dataclasses.replace(TMD(), **({"kind": "electromagnetic"} | {key: value}))
    assert info.value.key == f"tmd.{key}"
    with pytest.raises(ConfigError) as info:
        load_config(overrides=[f"tmd.{key}={json.dumps(value)}"])
    assert info.value.key == f"tmd.{key}"


def test_an_open_circuit_of_zero_resistance_is_refused():
    with pytest.raises(ConfigError, match="coil_resistance \\+ tmd.load_resistance"):
        TMD(kind="electromagnetic", coil_resistance=0.0, load_resistance=0.0)


def test_the_cli_refuses_a_negative_resistance(capsys):
    rc = main(["simulate", "--set", "tmd.kind=electromagnetic", "--set",
               "tmd.load_resistance=-3"])  # fmt: skip
    err = capsys.readouterr().err
    assert rc == 2
    assert "tmd.load_resistance" in err and "Traceback" not in err


def test_the_linear_model_has_no_electromagnetic_variant():
    with pytest.raises(ConfigError) as info:
        em_case().replace(model="linear")
    assert info.value.key == "tmd.kind"
    assert "linear" in info.value.message


def test_the_linear_analysis_takes_the_equivalent_damper():
    case = em_case()
    lp = linear_parameters(case)
    assert lp.b_a == pytest.approx(0.005 + 2.0**2 / 14.0, rel=1e-15)
    assert lp.b_a == linear_parameters(mechanical_twin(case)).b_a
    with pytest.raises(ConfigError) as info:
        linear_parameters(em_case(inductance=1e-3))
    assert info.value.key == "tmd.inductance"
    with pytest.raises(ConfigError) as info:
        linear_parameters(em_case(friction=0.01))
    assert info.value.key == "tmd.friction"


# -- L = 0 is the mechanical TMD of b = K^2 / R ------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("pose", [(0.0, 0.0), (0.15, -0.2)], ids=["centre", "off_centre"])
def test_no_inductance_equals_the_mechanical_tmd(pose):
    case = em_case(load_resistance=7.5).at_pose(*pose)
    mech = mechanical_twin(case)
    r_em = simulate(case)
    r_me = simulate(mech)
    assert r_em.status_code == r_me.status_code == SETTLED
    assert r_em.settling_time == pytest.approx(r_me.settling_time, rel=1e-6)
    assert r_em.peak == pytest.approx(r_me.peak, rel=1e-9)
    t = np.linspace(0.0, 1.2 * r_me.settling_time, 1201)
    a = simulate(case, t_eval=t).trajectory
    b = simulate(mech, t_eval=t).trajectory
    for name in ("z1", "v1", "z2", "v2"):
        x, y = getattr(a, name), getattr(b, name)
        err = np.max(np.abs(x - y)) / np.max(np.abs(y))
        assert err < 1e-6, f"{name}: {err:.3g}"
    assert np.all(a.y[:, 4] == 0.0)  # with L = 0 the current state stays 0


@pytest.mark.slow
def test_the_em_model_with_a_mechanical_tmd_is_the_paper_model():
    """model.kind = "nonlinear_em" with a mechanical TMD: the coil is off."""
    case = Case.paper().replace(solver=TIGHT)
    r_em = simulate(case.replace(model="nonlinear_em"))
    r_nl = simulate(case)
    assert r_em.settling_time == pytest.approx(r_nl.settling_time, rel=1e-6)
    acc = energy_accounts(r_em.energy_initial, r_em.energy_final, r_em.final_state)
    assert acc["harvested_energy"] == acc["coil_loss"] == acc["friction_loss"] == 0.0
    assert acc["other_loss"] > 0.9 * r_em.energy_initial


# -- energy ------------------------------------------------------------------------------

BALANCE_CASES = {
    "L=0": {},
    "inductance": {"inductance": 2e-3},
    "friction": {"friction": 0.02},
    "inductance_friction": {"inductance": 2e-3, "friction": 0.02, "load_resistance": 30.0},
}


@pytest.mark.slow
@pytest.mark.parametrize("label", list(BALANCE_CASES))
def test_the_energy_balance_closes(label):
    case = em_case(**BALANCE_CASES[label]).at_pose(0.1, -0.05)
    r = simulate(case)
    assert r.status_code == SETTLED
    acc = energy_accounts(r.energy_initial, r.energy_final, r.final_state)
    assert acc["harvested_energy"] > 0.05 * r.energy_initial
    assert acc["coil_loss"] == pytest.approx(
        acc["harvested_energy"] * case.tmd.coil_resistance / case.tmd.load_resistance, rel=1e-6
    )
    assert (acc["friction_loss"] > 0.0) == (case.tmd.friction > 0.0)
    assert abs(acc["balance_residual"]) < 1e-6 * r.energy_initial, acc


@pytest.mark.slow
@pytest.mark.parametrize("label", ["inductance_friction", "friction"])
def test_energy_never_increases(label):
    case = em_case(**BALANCE_CASES[label])
    t = np.linspace(0.0, 6.0, 12001)
    traj = simulate(case, t_eval=t).trajectory
    e = np.array([EM.energy_numpy(case)(y) for y in traj.y])
    assert np.max(np.diff(e)) <= 1e-9 * e[0]
    assert e[-1] < 0.1 * e[0]
    # each account only grows, and with the energy they add up to E(0)
    acc = traj.y[:, 5:9]
    assert np.all(np.diff(acc, axis=0) >= -1e-15)
    total = e + acc.sum(axis=1)
    assert np.max(np.abs(total - e[0])) < 1e-7 * e[0]


@pytest.mark.slow
def test_the_engine_agrees_with_scipy_with_inductance_and_friction():
    """The contract tests run nonlinear_em on a mechanical TMD; this covers the coil.
    SciPy needs rtol 1e-13 here: at 1e-12 its own current is 2e-8 off (measured
    against 1e-13), the engine's at rtol 1e-11 5e-10."""
    case = em_case(inductance=5e-3, friction=0.02, friction_velocity=1e-2).at_pose(-0.1, 0.2)
    T = 2.0
    t = np.linspace(0.0, T, 401)
    traj = simulate(case, t_eval=t).trajectory
    f = EM.rhs_numpy(case)
    ref = solve_ivp(lambda tt, y: f(tt, y), (0.0, T), np.asarray(EM.pack(case).y0),
                    method="DOP853", rtol=1e-13, atol=1e-15, t_eval=t)  # fmt: skip
    assert ref.success
    for j, name in enumerate(EM.states):
        scale = np.max(np.abs(ref.y[j]))
        assert scale > 0.0, name
        err = np.max(np.abs(traj.y[:, j] - ref.y[j]))
        assert err <= 1e-8 * scale, f"{name}: {err / scale:.3g}"


@pytest.mark.slow
def test_the_response_tends_to_the_algebraic_current_as_the_inductance_vanishes():
    t = np.linspace(0.0, 3.0, 601)
    ref = simulate(em_case(), t_eval=t).trajectory
    scale = np.max(np.abs(ref.z1))
    errs = []
    for ind in (1e-2, 1e-3, 1e-4):
        case = em_case(inductance=ind)
        traj = simulate(case, t_eval=t).trajectory
        errs.append(np.max(np.abs(traj.z1 - ref.z1)) / scale)
        cur = coil_current(case, traj.y)
        cur0 = coil_current(em_case(), ref.y)
        if ind == 1e-4:
            # after the initial layer (the impulse starts the circuit at i = 0, the
            # algebraic current at K v0 / R; it catches up in a few L / R = 7 us)
            assert cur[0] == 0.0 and cur0[0] > 0.1
            assert np.max(np.abs(cur - cur0)[1:]) < 1e-3 * np.max(np.abs(cur0))
    # first order in the time constant L / R: each decade of L gains about one decade
    assert errs[0] > 5 * errs[1] > 25 * errs[2], errs
    assert errs[2] < 2e-3, errs


@pytest.mark.slow
def test_friction_reduces_the_harvested_energy():
    cases = [em_case(friction=f, load_resistance=10.0) for f in (0.0, 0.005, 0.02)]
    res = simulate_batch(cases)
    harvested = [
        energy_accounts(r.energy_initial, r.energy_final, r.final_state)["harvested_energy"]
        for r in (res[i] for i in range(len(cases)))
    ]
    assert harvested[0] > harvested[1] > harvested[2] > 0.0, harvested


# -- command line and study ---------------------------------------------------------------


@pytest.mark.slow
def test_simulate_json_reports_the_energies(capsys):
    rc = main(["simulate", "--json", "--set", "tmd.kind=electromagnetic", "--set",
               "tmd.damping=0.005", "--set", "tmd.friction=0.01"])  # fmt: skip
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    for k in ("harvested_energy", "coil_loss", "friction_loss"):
        assert out[k] > 0.0, k
    total = out["harvested_energy"] + out["coil_loss"] + out["friction_loss"] + out["other_loss"]
    assert total + out["energy_final"] == pytest.approx(out["energy_initial"], rel=1e-5)
    assert out["parameters"]["tmd"]["kind"] == "electromagnetic"
    rc = main(["simulate", "--json"])
    assert "harvested_energy" not in json.loads(capsys.readouterr().out)


@pytest.mark.slow
def test_simulate_csv_has_the_current(tmp_path):
    p = tmp_path / "r.csv"
    rc = main(["simulate", "--quiet", "--csv", str(p), "--samples", "50", "--set",
               "tmd.kind=electromagnetic", "--set", "tmd.inductance=1e-3"])  # fmt: skip
    assert rc == 0
    head = p.read_text().splitlines()[0].split(",")
    assert head == ["t_s", "z1_m", "v1_m_per_s", "z2_m", "v2_m_per_s", "i_A", "e_harvested_J",
                    "e_coil_J", "e_friction_J", "e_other_J"]  # fmt: skip


@pytest.mark.slow
def test_the_study_finds_an_interior_optimum(tmp_path, capsys):
    args = ["electromagnetic", "--json", "--quiet", "--out", str(tmp_path),
            "--set", "electromagnetic.n_load_resistances=7",
            "--set", "electromagnetic.load_resistance_min=0.5",
            "--set", "electromagnetic.load_resistance_max=500"]  # fmt: skip
    assert main(args) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["n_simulations"] == 2 * 7 + 3 and s["n_computed"] == s["n_simulations"]
    no_friction, friction = s["curves"]
    assert no_friction["friction"] == 0.0 and friction["friction"] == 0.02
    for c in s["curves"]:
        assert not c["optimum_at_edge"]
        assert c["optimum_settling_time"] < 0.1 * s["settling_time_no_tmd"]
        assert c["max_balance_residual"] < 1e-4
        assert 0.0 < c["harvested_fraction"] < 1.0
    assert friction["best_harvested_energy"] < no_friction["best_harvested_energy"]
    assert (tmp_path / "electromagnetic.nc").is_file()
    # its own Markdown report, like the other studies beyond the paper
    md = (tmp_path / "electromagnetic.md").read_text(encoding="utf-8")
    assert s["report"] == str(tmp_path / "electromagnetic.md")
    assert md.startswith("# cdpr-tmd: the electromagnetic TMD study")
    assert (
        f"| {no_friction['optimum_settling_time']:.4g} | {friction['optimum_settling_time']:.4g} |"
        in md
    )
    assert "](em_settling_time.png)" in md and "docs/electromagnetic.md" in md
    assert {p.name for p in tmp_path.glob("em_*.png")} == {
        "em_settling_time.png", "em_harvested_energy.png"}  # fmt: skip
    # a rerun reuses the file; plot redraws it
    assert main(args) == 0
    assert json.loads(capsys.readouterr().out)["n_computed"] == 0
    assert main(["plot", str(tmp_path / "electromagnetic.nc"), "--json"]) == 0


def test_the_study_refuses_a_bad_grid(capsys):
    rc = main(["electromagnetic", "--set", "electromagnetic.load_resistance_min=0"])
    assert rc == 2
    assert "electromagnetic.load_resistance_min" in capsys.readouterr().err


def test_load_case_reads_the_electromagnetic_keys():
    c = load_case(overrides=["tmd.kind=electromagnetic", "tmd.inductance=0.002",
                             "tmd.friction_velocity=0.01"])  # fmt: skip
    assert c.tmd.inductance == 0.002 and c.tmd.friction_velocity == 0.01
    assert c.describe()["tmd"]["kind"] == "electromagnetic"
