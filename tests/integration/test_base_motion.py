"""Base motion of the frame out of the plane (``[base]``, docs/loads.md): the cable
anchors move with z_b(t), the cables act on z1 - z_b and v1 - dz_b/dt, the air damping
on the absolute velocity.  Checked against the linear model's closed-form
transmissibility, SciPy's DOP853 on the model's NumPy right-hand side, a rigid
translation of platform and frame, and the command line's handling of bad input."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from test_config_cli import run_cli, sets
from test_loads import steady_z1

from cdpr_tmd import Case, Excitation, Solver
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.model import loads
from cdpr_tmd.model.linear import linear_parameters
from cdpr_tmd.model.params import Base
from cdpr_tmd.model.systems import get_system
from cdpr_tmd.numerics.engine import LANE_WIDTHS, pack, run_packed, simulate

NONE = Excitation("none", impulse=0.0)


# A heavily damped platform: the transient is gone long before t_max.
LINEAR = Case.paper().replace(
    model="linear", air_damping=3.0, excitation=NONE, solver=Solver(t_max=60.0)
)


@pytest.mark.slow  # the linear model's base-motion kernel
@pytest.mark.parametrize("ratio", [0.5, 1.0, 1.7])
def test_linear_transmissibility_is_the_closed_form(ratio):
    case = LINEAR.without_tmd()
    lp = linear_parameters(case)
    m, k, c = lp.m_e, lp.k_e, lp.b_e
    w = ratio * math.sqrt(k / m)
    f, zb = w / (2.0 * math.pi), 1e-3
    case = case.replace(base=Base("harmonic", amplitude=zb, frequency=f))
    # m z1'' = -k (z1 - z_b) - c z1': the air damps the absolute velocity.
    expected = zb * k / abs(k - m * w**2 + 1j * c * w)
    assert steady_z1(case, f) == pytest.approx(expected, rel=1e-6)


@pytest.mark.slow  # the linear model's base-motion kernel
@pytest.mark.parametrize("ratio", [0.8, 1.25])
def test_linear_tmd_transmissibility_is_the_2dof_closed_form(ratio):
    case = LINEAR.with_tmd(0.057, 22.6, 0.25)
    lp = linear_parameters(case)
    w = ratio * math.sqrt(lp.k_e / lp.m_e)
    f, zb = w / (2.0 * math.pi), 2e-3
    case = case.replace(base=Base("harmonic", amplitude=zb, frequency=f))
    za = 22.6 + 1j * w * 0.25
    mat = np.array(
        [[lp.k_e - lp.m_e * w**2 + 1j * w * lp.b_e + za, -za], [-za, za - 0.057 * w**2]]
    )
    z1 = np.linalg.solve(mat, np.array([lp.k_e * zb, 0.0]))[0]  # the spring carries z_b
    assert steady_z1(case, f) == pytest.approx(abs(z1), rel=1e-6)


def against_scipy(case: Case, t_end: float, rel: float) -> float:
    """The engine's sampled response against DOP853 at tight tolerance on the model's
    NumPy right-hand side with the NumPy force and frame motion; returns the largest
    error over the largest |state| (every state within ``rel`` of its largest value)."""
    s = get_system(case.system_kind)
    t = np.linspace(0.0, t_end, 401)
    y = simulate(case, t_eval=t).trajectory.y
    f = s.rhs_numpy(case)
    ex, b = case.excitation, case.base
    step = min(loads.max_step(ex), loads.max_step(b))

    def rhs(tt, yy):
        return f(tt, yy, float(loads.force(ex, tt)), float(loads.force(b, tt)),
                 float(loads.velocity(b, tt)))  # fmt: skip

    ref = solve_ivp(rhs, (0.0, t_end), np.asarray(s.pack(case).y0, dtype=float),
                    method="DOP853", rtol=1e-12, atol=1e-14, t_eval=t, max_step=step)  # fmt: skip
    assert ref.success, ref.message
    assert np.max(np.abs(ref.y[s.watched])) > 1e-5  # the frame moves the platform
    worst = 0.0
    for j, name in enumerate(s.states):
        scale = float(np.max(np.abs(ref.y[j])))
        err = float(np.max(np.abs(y[:, j] - ref.y[j])))
        assert err <= rel * scale + 1e-13, f"{name}: {err:.3g} of {scale:.3g}"
        worst = max(worst, err / scale if scale > 0 else 0.0)
    return worst


TIGHT = Solver(t_max=2.0, rtol=1e-11, atol=1e-13)
HARMONIC_BASE = Base("harmonic", amplitude=2e-3, frequency=3.3)
RANDOM_BASE = Base("random", rms=1e-3, frequency_low=0.5, frequency_high=12.0, duration=1.2,
                   seed=3)  # fmt: skip


@pytest.mark.slow  # the base-motion kernel
def test_nonlinear_harmonic_base_against_scipy():
    # Off the centre: the cables' damping and nonlinearity both see z1 - z_b.
    case = Case.paper().replace(excitation=NONE, base=HARMONIC_BASE, solver=TIGHT)
    against_scipy(case, 2.0, 1e-9)


@pytest.mark.slow  # an off-centre pose's kernel
def test_nonlinear_base_and_force_together_against_scipy():
    # A force ending at 0.7 s and the frame moving until 1.3 s: the stretch ends twice.
    ex = Excitation("harmonic", impulse=0.0, amplitude=0.5, frequency=2.0, duration=0.7)
    base = Base("harmonic", amplitude=2e-3, frequency=4.1, duration=1.3)
    case = Case.paper().at_pose(0.1, -0.15).replace(excitation=ex, base=base, solver=TIGHT)
    against_scipy(case, 2.0, 1e-9)
    # ... and the other way round: the frame stops first.
    ex = Excitation("harmonic", impulse=0.0, amplitude=0.5, frequency=2.0, duration=1.3)
    base = Base("harmonic", amplitude=2e-3, frequency=4.1, duration=0.7)
    case = case.replace(excitation=ex, base=base)
    against_scipy(case, 2.0, 1e-9)


@pytest.mark.slow  # the base-motion kernel
def test_random_base_against_scipy():
    case = Case.paper().replace(excitation=NONE, base=RANDOM_BASE, solver=TIGHT)
    against_scipy(case, 2.0, 1e-7)


@pytest.mark.slow  # the base-motion kernel
def test_record_base_against_scipy(tmp_path):
    p = tmp_path / "zb.csv"
    p.write_text("t_s,zb_m\n0,0\n0.2,0.001\n0.5,-0.002\n0.9,0.0005\n1.1,0\n", encoding="utf-8")
    base = Base("record", file=str(p))
    case = Case.paper().replace(excitation=NONE, base=base, solver=TIGHT)
    against_scipy(case, 2.0, 1e-7)


# Every model that declares base_states, without a TMD: platform and frame translating
# together at the velocity the impulse gives (z1 = z_b = V t) feel no cable force, and
# (no air damping) nothing else, so z1 stays z_b.
RIGID_KINDS = ["nonlinear", "linear", "translational_3dof", "rigid_body"]


@pytest.mark.slow  # the base-motion kernels
@pytest.mark.parametrize("kind", RIGID_KINDS)
def test_rigid_translation_gives_no_cable_force(kind, tmp_path):
    v, t_end = 0.01, 1.0
    p = tmp_path / "ramp.csv"
    p.write_text(f"0,0\n{t_end},{v * t_end!r}\n", encoding="utf-8")
    case = Case.paper().without_tmd().replace(
        model=kind, air_damping=0.0, rotational_damping=0.0,
        excitation=Excitation("impulse", impulse=v * Case.paper().platform_mass),
        base=Base("record", file=str(p)), solver=Solver(t_max=t_end),
    )  # fmt: skip
    t = np.linspace(0.0, t_end, 51)
    r = simulate(case, t_eval=t)
    z1 = r.trajectory.z1
    # Round-off only: the cables see the platform's position less the frame's, each
    # rounded (~1e-18 m here), and their stiffness makes a force of that; measured
    # 7.1e-15 m before the kernels' fused multiply-adds, 1.9e-14 m after (the same
    # order, other roundings), against ~1e-3 m with the frame still (below).
    assert np.max(np.abs(z1 - v * t)) <= 1e-11 * v * t_end
    # Against the frame standing still, the same impulse makes the platform oscillate.
    still = simulate(case.replace(base=Base()), t_eval=t).trajectory.z1
    assert np.max(np.abs(still - v * t)) > 0.1 * v * t_end


def test_fixed_frame_is_the_default_and_unchanged():
    case = Case.paper()
    assert case.base == Base() and not case.base.active
    assert not pack([case]).moving_frame
    # A frame that does not move runs the default kernel: same numbers.
    assert np.array_equal(run_packed(pack([case])), run_packed(pack([case.replace(base=Base())])))


@pytest.mark.slow  # the off-centre pose's base-motion kernel
def test_base_results_identical_for_every_lane_count():
    base = Case.paper().replace(excitation=NONE, solver=Solver(t_max=3.0))
    cases = [
        base.replace(base=HARMONIC_BASE),
        base.replace(base=RANDOM_BASE),
        base.at_pose(0.1, -0.15).replace(base=HARMONIC_BASE),
        base.replace(base=Base("harmonic", amplitude=1e-3, frequency=2.0, duration=1.0)),
        base,  # a fixed frame in a moving-frame batch
        Case.paper(),  # the impulse beside them
    ]
    batch = pack(cases * 3)
    assert batch.moving_frame
    ref = run_packed(batch, lanes=1)
    for lanes in LANE_WIDTHS[1:]:
        assert np.array_equal(run_packed(batch, lanes=lanes), ref, equal_nan=True), lanes
    # The fixed-frame cases give the same numbers in the moving-frame kernel.
    alone = run_packed(pack(cases[4:]))
    assert np.array_equal(ref[4:6], alone, equal_nan=True)


@pytest.mark.slow  # the base-motion kernel
def test_base_motion_ends_then_free_response_settles():
    base = Base("harmonic", amplitude=2e-3, frequency=2.0, duration=1.0)
    case = Case.paper().replace(excitation=NONE, base=base, solver=Solver(t_max=60.0))
    r = simulate(case)
    assert r.settled and r.settling_time > 1.0
    forever = simulate(case.replace(base=Base("harmonic", amplitude=2e-3, frequency=2.0),
                                    solver=Solver(t_max=5.0)))  # fmt: skip
    assert forever.status == "NOT_SETTLED" and forever.t_end == pytest.approx(5.0)


BAD_BASE = [
    ({"kind": "harmonic", "amplitude": 1e-3}, "base.frequency", "must be in"),
    ({"kind": "harmonic", "frequency": 2.0}, "base.amplitude", "must be in"),
    ({"kind": "harmonic", "amplitude": 1e-3, "frequency": -2.0}, "base.frequency", "must be in"),
    (
        {
            "kind": "random",
            "rms": 1e-3,
            "frequency_low": 5.0,
            "frequency_high": 2.0,
            "duration": 1.0,
        },
        "base.frequency_low",
        "below",
    ),  # fmt: skip
    (
        {
            "kind": "random",
            "rms": -1e-3,
            "frequency_low": 1.0,
            "frequency_high": 2.0,
            "duration": 1.0,
        },
        "base.rms",
        "must be in",
    ),  # fmt: skip
    (
        {"kind": "random", "rms": 1e-3, "frequency_low": 1.0, "frequency_high": 2.0},
        "base.duration",
        "must be in",
    ),  # fmt: skip
    ({"kind": "record"}, "base.file", "needs a CSV"),
    ({"kind": "shake"}, "base.kind", "one of"),
]


@pytest.mark.parametrize(("kw", "key", "what"), BAD_BASE)
def test_bad_base_names_the_key(kw, key, what):
    with pytest.raises(ConfigError, match=what) as err:
        Base(**kw)
    assert err.value.key == key


@pytest.mark.parametrize(
    ("items", "key"),
    [
        (["base.kind=harmonic", "base.amplitude=0.001"], "base.frequency"),
        (["base.kind=harmonic", "base.amplitude=0.001", "base.frequency=1e4"], "base.frequency"),
        (
            [
                "base.kind=harmonic",
                "base.amplitude=0.001",
                "base.frequency=2",
                "base.duration=100",
                "solver.t_max=50",
            ],
            "base.duration",
        ),  # fmt: skip
        (
            [
                "base.kind=random",
                "base.rms=0.001",
                "base.frequency_low=3",
                "base.frequency_high=2",
                "base.duration=1",
            ],
            "base.frequency_low",
        ),  # fmt: skip
        (
            [
                "base.kind=random",
                "base.rms=-0.001",
                "base.frequency_low=1",
                "base.frequency_high=2",
                "base.duration=1",
            ],
            "base.rms",
        ),  # fmt: skip
        (["base.kind=sway"], "base.kind"),
        (["base.amplitude=100"], "base.amplitude"),
    ],
)
def test_cli_bad_base_exits_2_naming_the_key(capsys, items, key):
    rc, out, err = run_cli(capsys, *sets(*items))
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and key in lines[0] and "Traceback" not in err


@pytest.mark.parametrize(
    ("text", "line", "what"),
    [("0,0\n0.2,0.001\n0.1,0\n", 3, "increase strictly"), ("0,0\n0.1,nan\n", 2, "finite")],
)
def test_cli_bad_base_record_names_the_file_and_line(capsys, tmp_path, text, line, what):
    p = tmp_path / "zb.csv"
    p.write_text(text, encoding="utf-8")
    rc, out, err = run_cli(capsys, *sets("base.kind=record", f'base.file="{p}"'))
    assert rc == 2
    assert "base.file" in err and f"line {line}" in err and what in err
    assert len(err.strip().splitlines()) == 1


@pytest.mark.slow  # the base-motion kernel
def test_cli_csv_has_zb_and_json_metrics(capsys, tmp_path):
    out_csv = tmp_path / "r.csv"
    items = sets("excitation.kind=none", "base.kind=harmonic", "base.amplitude=0.002",
                 "base.frequency=2.5", "base.duration=6", "solver.t_max=30")  # fmt: skip
    rc, out, err = run_cli(capsys, *items, "--csv", str(out_csv), "--samples", "201", "--json")
    assert rc == 0, err
    summary = json.loads(out)
    header = out_csv.read_text(encoding="utf-8").splitlines()[0].split(",")
    assert header[-2:] == ["f_N", "zb_m"]
    data = np.loadtxt(out_csv, delimiter=",", skiprows=1)
    t, zb = data[:, 0], data[:, -1]
    base = Base("harmonic", amplitude=0.002, frequency=2.5, duration=6.0)
    assert np.allclose(zb, loads.force(base, t), rtol=0, atol=1e-11)  # t to 12 digits
    assert np.all(data[:, -2] == 0.0)  # no force
    assert summary["load_end"] == pytest.approx(6.0)
    assert summary["status"] == "SETTLED"
    assert summary["residual_settling_time"] == pytest.approx(summary["settling_time"] - 6.0)
    assert summary["peak"] > 0.0 and summary["rms_z1"] > 0.0
    # Over the frame's last 10 periods (4 s of its 6 s), before it stops.
    assert summary["steady_amplitude"] is not None and summary["steady_amplitude"] > 0.0
    assert summary["parameters"]["base"]["kind"] == "harmonic"


def test_configuration_round_trip_keeps_the_base(tmp_path):
    from cdpr_tmd.config import load_case
    from cdpr_tmd.config.loader import config_from_case, config_to_toml

    p = tmp_path / "zb.csv"
    p.write_text("0,0\n0.5,0.001\n1,0\n", encoding="utf-8")
    cfg = tmp_path / "c.toml"
    cfg.write_text('[base]\nkind = "record"\nfile = "zb.csv"\n', encoding="utf-8")
    case = load_case(cfg)  # a relative base.file is beside the configuration
    assert case.base.kind == "record" and loads.load_record(case.base)[1][1] == 0.001
    again = tmp_path / "again.toml"
    again.write_text(config_to_toml(config_from_case(case)), encoding="utf-8")
    assert load_case(again) == case
    assert "base" not in config_from_case(Case.paper())  # a fixed frame is not written


def test_an_edited_base_record_changes_the_study_key(tmp_path):
    from cdpr_tmd.studies.runner import case_key

    p = tmp_path / "zb.csv"
    p.write_text("0,0\n0.5,0.001\n1,0\n", encoding="utf-8")
    case = Case.paper().replace(base=Base("record", file=str(p)))
    before = case_key(case)
    p.write_text("0,0\n0.5,0.0025\n1,0\n", encoding="utf-8")  # (another size)
    assert case_key(case) != before
