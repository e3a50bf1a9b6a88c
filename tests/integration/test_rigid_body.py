"""The rigid-body platform model (``model.kind = "rigid_body"``, issue 21;
``docs/rigid_body.md``): reduction to the 3-DOF model, the modes, the TMD's place, the
band bound, the configuration keys and their errors."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from cdpr_tmd import TMD, Case, LinearLaw, Solver
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.model import rigid_platform as rp
from cdpr_tmd.model.linear import linear_parameters
from cdpr_tmd.model.systems import get_system
from cdpr_tmd.model.tensions import equilibrium_tensions
from cdpr_tmd.numerics.engine import simulate

RIGID = get_system("rigid_body")
TIGHT = Solver(t_max=3.0, rtol=1e-11, atol=1e-13, max_steps=10_000_000)


def rigid(**kw) -> Case:
    return Case.paper().replace(model="rigid_body", **kw)


# -- reduction to the 3-DOF model --------------------------------------------------------


@pytest.mark.slow
def test_equals_the_3dof_model_at_the_centre():
    """At the centre of the symmetric robot nothing tilts: z1, x1, y1 and the TMD follow
    the 3-DOF model, and the settling time is the same."""
    t = np.linspace(0.0, 3.0, 301)
    r_rb = simulate(rigid(solver=TIGHT), t_eval=t)
    tr_rb = r_rb.trajectory
    r_3 = simulate(rigid(solver=TIGHT).replace(model="translational_3dof"), t_eval=t)
    tr_3 = r_3.trajectory
    peak = np.max(np.abs(tr_3.z1))
    for name in ("z1", "v1", "z2", "v2"):
        assert np.max(np.abs(getattr(tr_rb, name) - getattr(tr_3, name))) <= 1e-8 * np.max(
            np.abs(getattr(tr_3, name))
        ), name
    assert np.max(np.abs(tr_rb.y[:, 8:14])) == 0.0  # no rotation at all
    assert peak > 1e-2
    long = Solver(t_max=60.0, rtol=1e-10, atol=1e-12)
    a = simulate(rigid(solver=long)).settling_time
    b = simulate(rigid(solver=long).replace(model="translational_3dof")).settling_time
    assert math.isfinite(a) and a == pytest.approx(b, abs=1e-6)


@pytest.mark.slow
def test_reduces_to_the_3dof_model_when_the_attitude_is_held():
    """Off the centre the platform tilts; with a huge inertia the attitude stays put and
    the translations are the 3-DOF model's (the difference shrinks with 1 / I)."""
    t = np.linspace(0.0, 1.0, 201)
    case = rigid(solver=Solver(t_max=1.0, rtol=1e-11, atol=1e-13)).at_pose(0.3, -0.3)
    ref = simulate(case.replace(model="translational_3dof"), t_eval=t).trajectory
    errs = []
    for scale in (1e4, 1e5):
        held = case.replace(inertia=tuple(scale * case.platform_inertia))
        tr = simulate(held, t_eval=t).trajectory
        errs.append(
            max(
                np.max(np.abs(getattr(tr, n) - getattr(ref, n))) / np.max(np.abs(getattr(ref, n)))
                for n in ("z1", "x1", "y1", "z2")
            )
        )
    free = simulate(case, t_eval=t).trajectory
    free_err = np.max(np.abs(free.z1 - ref.z1)) / np.max(np.abs(ref.z1))
    assert free_err > 1e-2  # the free platform does differ
    # Measured: 6.6e-3 and 7.4e-4 of the peaks (the tilt grows as M t^2 / (2 I)).
    assert errs[1] < 2e-3
    assert errs[1] < errs[0] / 5.0  # converges as 1 / I


# -- modes ---------------------------------------------------------------------------


def test_modes_at_the_centre_match_the_closed_forms():
    """Centre of the symmetric robot: heave sqrt(sum T/l0 / m); roll and pitch
    sqrt(K_tilt / I_x) with K_tilt = sum T b_y^2 / l0 (the cables' lateral springs) +
    sum T |b| (1 - n_x^2) (the tensions' moment as the attachment points swing in)."""
    case = rigid()
    modes = rp.out_of_plane_modes(case)
    l0 = case.rest_lengths()
    T = np.asarray(case.pretension)
    b = np.array(case.robot.platform_anchors)
    n = (np.array(case.robot.frame_anchors) - b) / l0[:, None]
    heave = math.sqrt(np.sum(T / l0) / case.platform_mass)
    k_tilt = np.sum(T * b[:, 1] ** 2 / l0) + np.sum(T * np.hypot(*b.T) * (1 - n[:, 0] ** 2))
    tilt = math.sqrt(k_tilt / case.platform_inertia[0])
    f = [m["frequency_rad_s"] for m in modes]
    assert f == sorted(f)
    assert f[0] == pytest.approx(heave, rel=1e-7)
    assert f[1] == pytest.approx(tilt, rel=1e-6) and f[2] == pytest.approx(tilt, rel=1e-6)
    assert modes[0]["heave"] == pytest.approx(1.0) and abs(modes[0]["roll"]) < 1e-9


def test_off_centre_the_lowest_mode_tilts_and_is_softer():
    """Off the centre heave and tilt couple: the lowest mode tilts and lies below the
    3-DOF model's frequency; the linear analysis tunes for its modal mass."""
    case = rigid().at_pose(0.3, -0.3)
    modes = rp.out_of_plane_modes(case)
    three = case.replace(model="translational_3dof")
    assert modes[0]["frequency_rad_s"] < 0.99 * three.natural_frequency()
    assert abs(modes[0]["roll"]) > 0.1 and abs(modes[0]["pitch"]) > 0.1
    lp = linear_parameters(case)
    assert lp.natural_frequency() == pytest.approx(modes[0]["frequency_rad_s"], rel=1e-12)
    assert lp.m_e > case.platform_mass  # the tilt makes the TMD's point see more mass


def test_3dof_linear_uses_the_equilibrium_tensions():
    """The 3-DOF model's linear stiffness is sum T_i / l0_i at its equilibrium tensions
    (it was the equal pretension's: 20.34 rad/s printed, 21.51 rad/s run)."""
    case = Case.paper().replace(model="translational_3dof").at_pose(0.3, -0.3)
    T = equilibrium_tensions(case).tensions
    k = float(np.sum(T / case.rest_lengths()))
    assert linear_parameters(case).k_e == pytest.approx(k, rel=1e-12)
    assert case.describe()["natural_frequency"] == pytest.approx(math.sqrt(k), rel=1e-12)
    paper = case.replace(model="nonlinear")
    assert abs(paper.natural_frequency() - case.natural_frequency()) > 0.5


@pytest.mark.slow
def test_linear_json_lists_the_out_of_plane_modes():
    out = subprocess.run(
        [sys.executable, "-m", "cdpr_tmd", "linear", "--json", "--set", "model.kind=rigid_body",
         "--set", "pose.x=0.3", "--set", "pose.y=-0.3"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    modes = d["out_of_plane_modes"]
    assert len(modes) == 3
    assert set(modes[0]) == {"frequency_rad_s", "heave", "roll", "pitch"}
    f = [m["frequency_rad_s"] for m in modes]
    assert f == sorted(f)
    assert d["natural_frequency"]["rad_s"] == pytest.approx(f[0])


# -- the TMD's place -----------------------------------------------------------------------


@pytest.mark.slow
def test_an_off_centre_tmd_adds_a_moment():
    """At the centre a TMD at the centre leaves the platform level; the same TMD at the
    platform's edge tilts it about y (pitch) and not about x."""
    t = np.linspace(0.0, 1.0, 101)
    centre = simulate(rigid(solver=Solver(t_max=1.0)), t_eval=t).trajectory
    off = rigid(solver=Solver(t_max=1.0)).with_tmds([TMD(position=(0.05, 0.0))])
    edge = simulate(off, t_eval=t).trajectory
    assert np.max(np.abs(centre.wy)) == 0.0
    assert np.max(np.abs(edge.wy)) > 1e-3
    assert np.max(np.abs(edge.wx)) < 1e-12 * np.max(np.abs(edge.wy))


@pytest.mark.slow
def test_two_tmds_off_centre_conserve_energy_without_damping():
    case = rigid(air_damping=0.0, damping=LinearLaw.constant(0.0)).at_pose(0.2, -0.1)
    case = case.with_tmds(
        [
            TMD(0.03, 12.0, 0.0, position=(0.05, 0.05)),
            TMD(0.03, 12.0, 0.0, position=(-0.05, -0.05)),
        ]
    ).replace(solver=Solver(t_max=5.0, rtol=1e-11, atol=1e-13))
    t = np.linspace(0.0, 5.0, 1001)
    tr = simulate(case, t_eval=t).trajectory
    e = RIGID.energy_numpy(case)
    energies = np.array([e(y) for y in tr.y])
    assert np.max(np.abs(energies - energies[0])) <= 1e-8 * energies[0]
    assert np.max(np.abs(tr.z2)) > 1e-3 and np.max(np.abs(tr.z3)) > 1e-3
    assert np.max(np.abs(tr.y[:, 8:11])) > 1e-3  # it tilts


@pytest.mark.slow
def test_rhs_numpy_agrees_with_the_compiled_functions_off_centre_with_two_tmds():
    """The kernel's right-hand side (the njit functions summed over the cables) at a
    random state equals the independent NumPy one."""
    case = rigid(rotational_damping=0.01).at_pose(0.3, -0.3)
    case = case.with_tmds(
        [TMD(position=(0.03, -0.02)), TMD(0.03, 10.0, 0.1, position=(-0.04, 0.01))]
    )
    pk = RIGID.pack(case)
    rng = np.random.default_rng(3)
    y = rng.normal(size=RIGID.n_states) * 0.01
    y[16:] = 0.0  # the empty slot at rest
    nc = pk.table.size // len(RIGID.table_fields)
    ents = [tuple(pk.table[q * nc + i] for q in range(len(RIGID.table_fields))) for i in range(nc)]
    x = RIGID.entry_context(tuple(y), pk.params)  # the rotation, once per state
    s = np.sum([RIGID.entry_force(tuple(y), pk.params, e, x) for e in ents], axis=0)
    d = np.array(RIGID.rhs(0.0, tuple(y), pk.params, 0.3, tuple(s), x))
    ref = RIGID.rhs_numpy(case)(0.0, y, 0.3)
    assert np.allclose(d, ref, rtol=1e-12, atol=1e-12 * np.max(np.abs(ref)))
    se = sum(RIGID.entry_energy(tuple(y), pk.params, e) for e in ents)
    assert RIGID.energy(tuple(y), pk.params, se) == pytest.approx(RIGID.energy_numpy(case)(y))


# -- the band bound ----------------------------------------------------------------------


@pytest.mark.parametrize("pose", [(0.0, 0.0), (0.1, -0.1), (0.375, -0.375), (0.375, 0.0)])
def test_band_bound_lies_below_the_numerical_minimum(pose):
    """The kernel's band energy at b is below the minimum of the cables' potential over
    the other five coordinates at heave b, also at heaves the pack check does not use."""
    case = rigid().at_pose(*pose)
    p = RIGID.pack(case).params
    kb = p[RIGID.param_index("k_band")]
    assert p[RIGID.param_index("band_offset")] == 0.0
    H = rp.stiffness_matrix(case)
    V = rp.cable_potential_numpy(case)
    for b in (3e-3, 3e-2, 5e-2):
        vmin = rp.condensed_minimum(V, H, b)
        assert kb * b * b <= vmin
        # ... and below it by the factor 0.99 and the quartic term only (c <= 200 m^-2).
        assert vmin <= kb * b * b * (1.0 + 200.0 * b * b) / 0.99


def test_no_bound_where_the_check_fails(monkeypatch):
    case = rigid().at_pose(0.2, 0.1)
    H = rp.stiffness_matrix(case)
    k = rp.condensed_heave_stiffness(H)
    assert rp.band_bound_holds(case, H, k)
    monkeypatch.setattr(rp, "BAND_SAFETY", 1.5)
    assert not rp.band_bound_holds(case, H, k)
    rp._ROW_CACHE.clear()
    p = RIGID.pack(case).params
    assert p[RIGID.param_index("band_offset")] == rp.NO_BOUND
    rp._ROW_CACHE.clear()


# -- keys and errors -------------------------------------------------------------------


def test_default_inertia_is_the_thin_plate():
    case = rigid(platform_mass=2.0)
    a = 0.1
    assert case.platform_inertia == pytest.approx([2 * a * a / 12, 2 * a * a / 12, 2 * a * a / 6])
    assert case.describe()["robot"]["inertia"] == pytest.approx(case.platform_inertia.tolist())


@pytest.mark.parametrize(
    ("inertia", "match"),
    [
        ((0.001, 0.001, 0.0025), "I_z"),
        ((0.003, 0.001, 0.001), "I_x"),
        ((0.001, 0.0, 0.001), "> 0"),
        ((0.001, -0.001, 0.001), "robot.inertia"),
        ((0.001, 0.001), "list"),
        (0.001, "thin uniform plate"),
    ],
)
def test_bad_inertia_names_the_key(inertia, match):
    with pytest.raises(ConfigError, match=match) as err:
        rigid(inertia=inertia)
    assert err.value.key == "robot.inertia"


def test_tmd_position_outside_the_platform_names_the_key():
    with pytest.raises(ConfigError) as err:
        rigid().with_tmds([TMD(position=(0.06, 0.0))])
    assert err.value.key == "tmd.position"
    with pytest.raises(ConfigError) as err:
        rigid().with_tmds([TMD(), TMD(position=(0.0, -0.07))])
    assert err.value.key == "tmd[2].position"
    rigid().with_tmds([TMD(position=(0.05, -0.05))])  # a corner is on the platform


@pytest.mark.parametrize("kind", ["nonlinear", "linear", "translational_3dof"])
def test_point_models_refuse_an_off_centre_tmd(kind):
    with pytest.raises(ConfigError, match="rigid_body") as err:
        Case.paper().replace(model=kind).with_tmds([TMD(position=(0.02, 0.0))])
    assert err.value.key == "tmd.position"


@pytest.mark.slow
@pytest.mark.parametrize(
    ("setting", "key"),
    [
        ("robot.inertia=[0.001, 0.001, 0.003]", "robot.inertia"),
        ("robot.inertia=[0.001, 0, 0.001]", "robot.inertia"),
        ("tmd.position=[0.2, 0.0]", "tmd.position"),
        ("robot.rotational_damping=-1", "robot.rotational_damping"),
    ],
)
def test_cli_exits_2_naming_the_key(setting, key):
    out = subprocess.run(
        [sys.executable, "-m", "cdpr_tmd", "simulate", "--set", "model.kind=rigid_body",
         "--set", setting],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert out.returncode == 2, out.stderr
    assert key in out.stderr
    assert "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_config_reads_inertia_and_positions(tmp_path):
    from cdpr_tmd.config import load_case

    cfg = tmp_path / "c.toml"
    cfg.write_text(
        '[model]\nkind = "rigid_body"\n[robot]\ninertia = [0.001, 0.0012, 0.002]\n'
        "rotational_damping = 0.002\n"
        "[[tmd]]\nmass = 0.03\nposition = [0.05, 0.0]\n[[tmd]]\nmass = 0.03\n"
        "position = [-0.05, 0.0]\n"
    )
    case = load_case(cfg)
    assert case.platform_inertia.tolist() == [0.001, 0.0012, 0.002]
    assert case.rotational_damping == 0.002
    assert [t.position for t in case.tmds] == [(0.05, 0.0), (-0.05, 0.0)]
