"""The loads beyond the impulse (docs/loads.md): harmonic, sweep, random and record
forces evaluated inside the compiled engine, against closed forms (the linear model's
receptance, with and without the TMD) and against SciPy's solve_ivp on the models'
independent NumPy right-hand sides; bit-identical across lane counts."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cdpr_tmd import Case, Excitation, Solver
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.model import loads
from cdpr_tmd.model.linear import linear_parameters
from cdpr_tmd.model.systems import get_system
from cdpr_tmd.numerics.engine import LANE_WIDTHS, pack, run_packed, simulate


def first_harmonic(t: np.ndarray, z: np.ndarray, omega: float) -> float:
    """Amplitude (m) of the least-squares fit a cos(omega t) + b sin(omega t) + c."""
    a = np.column_stack([np.cos(omega * t), np.sin(omega * t), np.ones_like(t)])
    coef = np.linalg.lstsq(a, z, rcond=None)[0]
    return float(math.hypot(coef[0], coef[1]))


def steady_z1(case: Case, freq: float, cycles: int = 20) -> float:
    """The engine's steady amplitude of z1 (m) over the last ``cycles`` periods."""
    t_end = case.solver.t_max
    t = np.linspace(t_end - cycles / freq, t_end, 40 * cycles + 1)
    r = simulate(case, t_eval=t)
    return first_harmonic(t, r.trajectory.z1, 2.0 * math.pi * freq)


def harmonic(freq: float, amp: float = 0.5, phase: float = 0.3, duration: float = 0.0):
    return Excitation(
        "harmonic", impulse=0.0, amplitude=amp, frequency=freq, phase=phase, duration=duration
    )


# A heavily damped platform: the transient is gone long before t_max.
LINEAR = Case.paper().replace(model="linear", air_damping=3.0, solver=Solver(t_max=60.0))


@pytest.mark.slow  # the linear model's kernel
@pytest.mark.parametrize("ratio", [0.5, 1.0, 1.7])
def test_linear_harmonic_amplitude_is_the_closed_form(ratio):
    case = LINEAR.without_tmd()
    lp = linear_parameters(case)
    m, k, c = lp.m_e, lp.k_e, lp.b_e
    w = ratio * math.sqrt(k / m)
    f, amp = w / (2.0 * math.pi), 0.5
    case = case.replace(excitation=harmonic(f, amp))
    expected = amp / math.sqrt((k - m * w**2) ** 2 + (c * w) ** 2)
    assert steady_z1(case, f) == pytest.approx(expected, rel=1e-6)


@pytest.mark.slow  # the linear model's kernel
@pytest.mark.parametrize("ratio", [0.8, 0.97, 1.25])
def test_linear_tmd_harmonic_amplitude_is_the_2dof_receptance(ratio):
    case = LINEAR.with_tmd(0.057, 22.6, 0.25)
    lp = linear_parameters(case)
    w = ratio * math.sqrt(lp.k_e / lp.m_e)
    f, amp = w / (2.0 * math.pi), 0.3
    case = case.replace(excitation=harmonic(f, amp))
    # [k_e + k_a - m_e w^2 + i w (b_e + b_a),  -(k_a + i w b_a)] [Z1]   [F]
    # [-(k_a + i w b_a),          k_a - m_a w^2 + i w b_a     ] [Z2] = [0]
    za = 22.6 + 1j * w * 0.25
    mat = np.array(
        [[lp.k_e - lp.m_e * w**2 + 1j * w * lp.b_e + za, -za], [-za, za - 0.057 * w**2]]
    )
    z1 = np.linalg.solve(mat, np.array([amp, 0.0]))[0]
    assert steady_z1(case, f) == pytest.approx(abs(z1), rel=1e-6)


def against_scipy(case: Case, t_end: float, rel: float = 1e-9) -> None:
    """The engine's sampled response against DOP853 at tight tolerance on the model's
    NumPy right-hand side with :func:`loads.force` (relative to the largest |state|;
    measured: 1e-11 to 2e-11 for the smooth loads, 2e-9 to 4e-9 for the interpolated
    tables, whose kinks both integrators step across)."""
    system = get_system(case.system_kind)
    rhs = system.rhs_numpy(case)
    ex = case.excitation
    t = np.linspace(0.0, t_end, 301)
    sol = solve_ivp(
        lambda s, y: rhs(s, y, float(loads.force(ex, s))),
        (0.0, t_end), np.array(system.pack(case).y0), method="DOP853", t_eval=t,
        rtol=1e-12, atol=1e-14, max_step=loads.max_step(ex),
    )  # fmt: skip
    assert sol.success
    r = simulate(case, t_eval=t)
    y = r.trajectory.y
    for j in range(y.shape[1]):
        scale = np.max(np.abs(sol.y[j]))
        assert np.max(np.abs(y[:, j] - sol.y[j])) <= rel * scale, system.states[j]


NONLINEAR = Case.paper().replace(solver=Solver(t_max=4.0, rtol=1e-11, atol=1e-13))


def test_nonlinear_harmonic_against_scipy():
    against_scipy(NONLINEAR.replace(excitation=harmonic(3.1, 2.0, 0.4)), 4.0)


@pytest.mark.parametrize("chirp", ["linear", "logarithmic"])
def test_nonlinear_sweep_against_scipy(chirp):
    ex = Excitation("sweep", impulse=0.0, amplitude=1.5, frequency_start=1.0,
                    frequency_end=6.0, duration=3.0, chirp=chirp, phase=0.2)  # fmt: skip
    against_scipy(NONLINEAR.replace(excitation=ex), 4.0)


def test_sweep_frequency_moves_as_declared():
    """The instantaneous frequency (the phase's derivative) is f0 at 0 and f1 at T."""
    for chirp in ("linear", "logarithmic"):
        ex = Excitation("sweep", impulse=0.0, amplitude=1.0, frequency_start=2.0,
                        frequency_end=9.0, duration=5.0, chirp=chirp)  # fmt: skip
        dt = 1e-6
        for t, f in ((dt, 2.0), (5.0 - dt, 9.0)):
            inst = (loads.sweep_phase(ex, t + dt) - loads.sweep_phase(ex, t - dt)) / (
                4 * math.pi * dt
            )
            assert inst == pytest.approx(f, rel=1e-5)


def forced_cases() -> list[Case]:
    base = Case.paper().replace(solver=Solver(t_max=3.0))
    return [
        base.replace(excitation=harmonic(4.0, 1.0)),
        base.without_tmd().replace(excitation=harmonic(2.5, 0.7, duration=1.2)),
        base.replace(
            excitation=Excitation(
                "sweep",
                impulse=0.0,
                amplitude=1.0,
                frequency_start=1.0,
                frequency_end=8.0,
                duration=2.0,
            )
        ),  # fmt: skip
        base.at_pose(0.1, -0.2).replace(
            excitation=Excitation(
                "sweep",
                impulse=0.0,
                amplitude=2.0,
                frequency_start=7.0,
                frequency_end=1.5,
                duration=2.5,
                chirp="logarithmic",
            )
        ),  # fmt: skip
        base.replace(
            excitation=Excitation(
                "random",
                impulse=0.0,
                rms=1.0,
                frequency_low=1.0,
                frequency_high=20.0,
                duration=2.0,
                seed=3,
            )
        ),  # fmt: skip
        base.replace(excitation=Excitation("none", impulse=0.0)),
        base.replace(excitation=Excitation("impulse", 1.0)),
    ]


@pytest.mark.slow
def test_forced_results_identical_for_every_lane_count():
    batch = pack(forced_cases() * 3)
    ref, y_ref = run_packed(batch, 1, final_state=True)
    assert np.all(ref[:, 4] > 0)
    for lanes in LANE_WIDTHS[1:]:
        out, y_end = run_packed(batch, lanes, final_state=True)
        assert np.array_equal(out, ref, equal_nan=True), lanes
        assert np.array_equal(y_end, y_ref, equal_nan=True), lanes
    # A slice of the batch (a study's chunk) gives the same rows.
    part = batch.take(np.arange(2, 9))
    assert np.array_equal(run_packed(part, 4), ref[2:9], equal_nan=True)


def random_load(**kw) -> Excitation:
    args = dict(impulse=0.0, rms=0.8, frequency_low=5.0, frequency_high=20.0, duration=40.0,
                seed=11)  # fmt: skip
    return Excitation("random", **{**args, **kw})


def test_random_record_is_a_function_of_the_configuration():
    t, f = loads.random_record(random_load())
    loads._random_record.cache_clear()
    t2, f2 = loads.random_record(random_load())
    assert np.array_equal(t, t2) and np.array_equal(f, f2)
    assert not np.array_equal(f, loads.random_record(random_load(seed=12))[1])
    assert t[0] == 0.0 and t[-1] == 40.0 and np.all(np.diff(t) > 0)
    assert np.sqrt(np.mean(f**2)) == pytest.approx(0.8, rel=1e-12)


def test_random_record_spectrum_is_flat_in_the_band_and_small_outside():
    from scipy.signal import welch

    ex = random_load(duration=200.0)
    t, f = loads.random_record(ex)
    fs = 1.0 / (t[1] - t[0])
    freq, psd = welch(f, fs=fs, nperseg=1024)
    inside = (freq >= 6.0) & (freq <= 19.0)
    outside = (freq <= 3.5) | ((freq >= 22.0) & (freq <= 0.45 * fs))
    mean_in = psd[inside].mean()
    # Flat: the PSD averaged over each 1 Hz of the band within 20 % of the band's mean
    # (1024-point segments, ~125 averages, about 3 bins a hertz: a random error of about
    # 5 %), and the lower half of the band as strong as the upper; tiny outside.
    for lo in np.arange(6.0, 19.0):
        chunk = psd[(freq >= lo) & (freq < lo + 1.0)]
        assert abs(chunk.mean() / mean_in - 1.0) < 0.2, lo
    half = inside & (freq < 12.5)
    assert psd[half].mean() / psd[inside & ~half].mean() == pytest.approx(1.0, abs=0.1)
    # Outside: Welch's segments leak a little power to the lowest bins (their windowed
    # means); even so below 1e-3 of the total, and the record's own FFT holds none.
    assert psd[outside].sum() < 1e-3 * psd.sum()
    spec = np.abs(np.fft.rfft(f)) ** 2
    bins = np.fft.rfftfreq(f.size, t[1] - t[0])
    assert spec[(bins < 5.0) | (bins > 20.0)].sum() < 1e-20 * spec.sum()
    # The band holds the power: rms^2 = the PSD's integral over the band.
    df = freq[1] - freq[0]
    assert psd[(freq >= 5.0) & (freq <= 20.0)].sum() * df == pytest.approx(0.8**2, rel=0.05)


def test_random_force_in_the_engine_is_the_interpolated_record():
    """The engine against SciPy on the record's np.interp (the kernel's table look-up)."""
    ex = random_load(duration=1.5, frequency_high=15.0, frequency_low=1.0)
    against_scipy(NONLINEAR.replace(excitation=ex, solver=Solver(t_max=2.0, rtol=1e-11,
                                                               atol=1e-13)), 2.0, 1e-7)  # fmt: skip


def write_record(tmp_path, text: str):
    p = tmp_path / "load.csv"
    p.write_text(text)
    return p


def test_record_file_is_read_and_integrated(tmp_path):
    t = np.linspace(0.0, 1.2, 37)
    rows = "\n".join(
        f"{a!r},{b!r}"
        for a, b in zip(t.tolist(), (3.0 * np.sin(7.0 * t) + t).tolist(), strict=True)
    )
    p = write_record(tmp_path, "# a measured load\ntime_s,force_N\n" + rows + "\n")
    ex = Excitation("record", impulse=0.0, file=str(p))
    tt, ff = loads.load_record(ex)
    assert np.array_equal(tt, t)
    assert loads.load_end(ex) == 1.2
    assert loads.force(ex, 0.5) == pytest.approx(np.interp(0.5, t, ff))
    assert loads.force(ex, 1.3) == 0.0
    against_scipy(NONLINEAR.replace(excitation=ex, solver=Solver(t_max=1.6, rtol=1e-11,
                                                               atol=1e-13)), 1.6, 1e-7)  # fmt: skip


@pytest.mark.parametrize(
    ("text", "line", "what"),
    [
        ("0,1\n0.2,2\n0.1,3\n", 3, "increase strictly"),
        ("0,1\n0.1,nan\n", 2, "finite"),
        ("0,1\n", None, "at least two rows"),
        ("t,f\n0,1\n0.1,x\n", 3, "not a number"),
        ("0,1\n0.1,2,3\n", 2, "two fields"),
        ("-0.1,1\n0.1,2\n", 1, ">= 0"),
    ],
)
def test_bad_record_file_names_the_file_and_line(tmp_path, text, line, what):
    p = write_record(tmp_path, text)
    with pytest.raises(ConfigError) as err:
        Case.paper().replace(excitation=Excitation("record", impulse=0.0, file=str(p)))
    assert err.value.key == "excitation.file"
    assert str(p) in err.value.message and what in err.value.message
    if line is not None:
        assert f"line {line}:" in err.value.message


@pytest.mark.parametrize(
    ("kw", "key", "what"),
    [
        (dict(kind="harmonic", amplitude=1.0, frequency=0.0), "excitation.frequency", "1e-6"),
        (dict(kind="harmonic", amplitude=1.0, frequency=-2.0), "excitation.frequency", "1e-6"),
        (dict(kind="harmonic", amplitude=1.0, frequency=400.0), "excitation.frequency",
         "steps per period"),
        (dict(kind="harmonic", amplitude=1.0, frequency=2.0, duration=20.0),
         "excitation.duration", "past solver.t_max"),
        (dict(kind="sweep", amplitude=1.0, frequency_start=1.0, frequency_end=600.0,
              duration=5.0), "excitation.frequency_end", "steps per period"),
        (dict(kind="random", rms=1.0, frequency_low=5.0, frequency_high=5.0, duration=2.0),
         "excitation.frequency_low", "below excitation.frequency_high"),
        (dict(kind="random", rms=-1.0, frequency_low=1.0, frequency_high=5.0, duration=2.0),
         "excitation.rms", "1e-9"),
        (dict(kind="random", rms=1.0, frequency_low=1.0, frequency_high=5.0, duration=12.0),
         "excitation.duration", "past solver.t_max"),
        (dict(kind="random", rms=1.0, frequency_low=1.0, frequency_high=900.0, duration=9.0),
         "excitation.frequency_high", "one step per record sample"),
        (dict(kind="sweep", amplitude=1.0, frequency_start=1.0, frequency_end=5.0),
         "excitation.duration", "1e-6"),
        (dict(kind="quake"), "excitation.kind", '"harmonic", "sweep", "random", "record"'),
    ],
)  # fmt: skip
def test_bad_load_names_the_key(kw, key, what):
    solver = Solver(t_max=10.0, max_steps=20_000)
    with pytest.raises(ConfigError) as err:
        Case.paper().replace(excitation=Excitation(impulse=0.0, **kw), solver=solver)
    assert err.value.key == key
    assert what in err.value.message, err.value.message


def test_random_record_size_is_bounded():
    ex = Excitation("random", impulse=0.0, rms=1.0, frequency_low=1.0, frequency_high=9000.0,
                    duration=20.0)  # fmt: skip
    with pytest.raises(ConfigError) as err:
        Case.paper().replace(excitation=ex, solver=Solver(t_max=100.0, max_steps=10**9))
    assert err.value.key == "excitation.frequency_high"
    assert "samples" in err.value.message


def test_load_configuration_round_trip(tmp_path):
    from cdpr_tmd.config import case_from_config, config_from_case, config_to_toml, load_config

    p = write_record(tmp_path, "0,0\n0.5,2\n1.0,-1\n")
    for ex in (harmonic(3.0, 1.5, -0.7, duration=2.0), random_load(duration=5.0),
               Excitation("sweep", impulse=0.0, amplitude=1.0, frequency_start=4.0,
                          frequency_end=1.0, duration=3.0, chirp="logarithmic"),
               Excitation("record", impulse=0.0, file=str(p), transient=0.2)):  # fmt: skip
        case = Case.paper().replace(excitation=ex, solver=Solver(t_max=30.0))
        toml = tmp_path / "c.toml"
        toml.write_text(config_to_toml(config_from_case(case)))
        assert case_from_config(load_config(toml)) == case


def test_record_path_in_a_configuration_is_beside_it(tmp_path):
    from cdpr_tmd.config import load_case

    (tmp_path / "sub").mkdir()
    write_record(tmp_path / "sub", "0,0\n0.5,2\n")
    toml = tmp_path / "sub" / "c.toml"
    toml.write_text('[excitation]\nkind = "record"\nimpulse = 0.0\nfile = "load.csv"\n')
    case = load_case(toml)
    assert case.excitation.file == str(tmp_path / "sub" / "load.csv")


def test_an_edited_record_file_changes_the_study_key(tmp_path):
    """A study key takes the record's content (``studies.runner.case_key``), not only its
    path: results or checkpoints made from the old file are never reused for the new."""
    import os

    from cdpr_tmd.studies.runner import case_key
    from cdpr_tmd.studies.sweep import sweep_key

    p = write_record(tmp_path, "time_s,force_N\n0.0,0.0\n0.5,1.0\n1.0,0.0\n")
    case = Case.paper().replace(excitation=Excitation("record", impulse=0.0, file=str(p)))
    m, k = np.array([0.05]), np.array([15.0])
    before, key_before = case_key(case), sweep_key(case, m, k, "")
    assert before.startswith(repr(case)) and "record" in before
    p.write_text("time_s,force_N\n0.0,0.0\n0.5,2.0\n1.0,0.0\n")  # same path, new force
    os.utime(p, ns=(1, 10**18))  # a new modification time, whatever the clock's resolution
    assert case_key(case) != before and sweep_key(case, m, k, "") != key_before
    plain = Case.paper()
    assert case_key(plain) == repr(plain)  # the other kinds: their keys as before
