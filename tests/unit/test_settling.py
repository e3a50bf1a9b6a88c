"""Settling time: the damped linear oscillator in closed form, the sampled-response
analysis ``settling_info``, and the result status of runs that do not settle.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from cdpr_tmd import Case, Excitation, LinearLaw, Settling, Solver, simulate, simulate_batch
from cdpr_tmd.numerics.engine import FAILED_MAX_STEPS, NOT_SETTLED, SETTLED
from cdpr_tmd.numerics.settling import settling_info


# --------------------------------------------------------------------------------------
# 8. Linear damped oscillator: closed form and envelope bounds
# --------------------------------------------------------------------------------------
class Oscillator:
    """x(t) = (v0/wd) e^{-s t} sin(wd t), s = zeta w, wd = w sqrt(1 - zeta^2).

    Extrema: x' = 0 <=> tan(wd t) = wd / s, i.e. wd t_n = phi + n pi with
    phi = atan2(wd, s); there sin(wd t_n) = +-wd/w = +-sqrt(1 - zeta^2), so
    |x(t_n)| = A(t_n) sqrt(1 - zeta^2) with A(t) = (v0/wd) e^{-s t}.
    Peak = |x(t_0)|, band e = 0.02 peak.

    Bounds on the settling time T_s (last time |x| = e):
    * |x(t)| <= A(t) for all t, so |x| < e for t > T_hi with A(T_hi) = e:  T_s <= T_hi.
    * Let t_k be the last extremum with |x(t_k)| > e. Then T_s > t_k, and the next
      extremum t_k + pi/wd has A(t_k + pi/wd) sqrt(1 - zeta^2) <= e, i.e.
      t_k + pi/wd >= T* with A(T*) sqrt(1 - zeta^2) = e.  Hence T_s > T_lo = T* - pi/wd.
    * |x| decreases from t_k to the next zero of x, (k + 1) pi / wd (with
      t_k = (phi + k pi) / wd), so T_s < (k + 1) pi / wd: a second upper bound; the test
      uses T_hi = min(A^-1(e), (k + 1) pi / wd).
    The exact T_s is the root of |x| = e between t_k and that zero (brentq on x(t)).
    """

    def __init__(self, case: Case):
        m = case.platform_mass
        self.w = case.natural_frequency()
        self.s = case.air_damping / (2 * m)
        self.zeta = self.s / self.w
        self.wd = self.w * math.sqrt(1 - self.zeta**2)
        self.a0 = case.excitation.impulse / m / self.wd
        self.phi = math.atan2(self.wd, self.s)

    def x(self, t):
        return self.a0 * np.exp(-self.s * t) * np.sin(self.wd * t)

    def amp(self, t):
        return self.a0 * math.exp(-self.s * t)

    def analysis(self, band=0.02):
        sq = math.sqrt(1 - self.zeta**2)
        t0 = self.phi / self.wd
        peak = self.amp(t0) * sq
        e = band * peak
        half = math.pi / self.wd
        # Last extremum n with e^{-s n half} > band.
        n = math.ceil(math.log(1 / band) / (self.s * half)) - 1
        tk = t0 + n * half
        assert self.amp(tk) * sq > e >= self.amp(tk + half) * sq
        zero = (n + 1) * half
        sign = math.copysign(1.0, self.x(tk))
        ts = brentq(lambda t: sign * self.x(t) - e, tk, zero, xtol=1e-15)
        t_hi = math.log(self.a0 / e) / self.s
        t_star = math.log(self.a0 * sq / e) / self.s
        return dict(
            peak=peak,
            band=e,
            ts=ts,
            t_lo=t_star - half,
            t_hi=min(t_hi, zero),
            t_hi_envelope=t_hi,
            margin=self.amp(tk) * sq / e - 1.0,
        )


@pytest.mark.slow
@pytest.mark.parametrize("air_damping", [0.5, 1.0, 2.0])
def test_linear_oscillator_settling_time_within_envelope_bounds(air_damping):
    case = Case.paper().without_tmd().replace(model="linear", air_damping=air_damping)
    osc = Oscillator(case)
    a = osc.analysis()
    assert a["margin"] > 5e-3  # well-conditioned: the last extremum is clearly outside
    result = simulate(case)
    assert result.status_code == SETTLED and result.status == "SETTLED"
    assert result.peak == pytest.approx(a["peak"], rel=1e-6)
    assert result.band == pytest.approx(a["band"], rel=1e-6)
    ts = result.settling_time
    assert a["t_lo"] <= ts <= a["t_hi"] <= a["t_hi_envelope"]
    # The exact root: default tolerances locate it to ~1e-5 s (measured ~2e-6 s).
    assert ts == pytest.approx(a["ts"], abs=1e-4)
    # The peak is the first extremum.
    assert result.t_peak == pytest.approx(osc.phi / osc.wd, abs=1e-6)


@pytest.mark.slow
def test_settling_info_on_sampled_oscillator_matches_closed_form():
    """Sampled every dt = 1 ms, linear interpolation of the re-entry: errors come from
    the interpolation (~w dt^2 / (8 sqrt(2 margin)) ~ 1e-5 s) and from the sampled
    peak (relative ~ (w dt)^2 / 8 ~ 4e-5, shifting the band); 0.1 dt bounds both."""
    case = Case.paper().without_tmd().replace(model="linear", air_damping=1.0)
    osc = Oscillator(case)
    a = osc.analysis()
    dt = 1e-3
    t = np.arange(0.0, a["ts"] + 3.0, dt)
    info = settling_info(t, osc.x(t))
    assert info.settled
    assert info.peak == pytest.approx(a["peak"], rel=(osc.w * dt) ** 2 / 8 + 1e-12)
    assert info.peak <= a["peak"] * (1 + 1e-12)
    assert info.band == pytest.approx(0.02 * info.peak, rel=1e-15)
    assert info.settling_time == pytest.approx(a["ts"], abs=0.1 * dt)
    # And on the engine's sampled trajectory of the same case.
    result = simulate(case, t_eval=t)
    traj = result.trajectory
    info2 = settling_info(traj.t, traj.z1)
    assert info2.settling_time == pytest.approx(result.settling_time, abs=0.1 * dt)


def test_settling_info_agrees_with_engine_on_nonlinear_case():
    case = Case.paper()
    result = simulate(case, t_eval=np.arange(0.0, 12.0, 5e-4))
    traj = result.trajectory
    info = settling_info(traj.t, traj.z1)
    assert info.settled
    assert info.peak == pytest.approx(result.peak, rel=1e-4)
    assert info.settling_time == pytest.approx(result.settling_time, abs=5e-4)


def test_settling_info_hand_examples():
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    z = np.array([0.0, 1.0, -0.5, 0.01, 0.0])
    info = settling_info(t, z, band=0.02)
    assert info.peak == 1.0 and info.band == pytest.approx(0.02)
    # Last outside sample at t = 2 (z = -0.5), next z = +0.01: the signed response is
    # interpolated, so it falls through -0.02 at 2 + 0.48 / 0.51.
    assert info.settling_time == pytest.approx(2.0 + 0.48 / 0.51, rel=1e-15)
    assert info.settled
    # Absolute band of 0.6 m: last outside sample is t = 1 (1.0 > 0.6 >= 0.5); |z| falls
    # linearly from 1.0 to 0.5 over [1, 2] (no sign change), so it crosses 0.6 at 1.8.
    z_pos = np.abs(z)
    info = settling_info(t, z_pos, band=0.6, mode="absolute")
    assert info.settling_time == pytest.approx(1.0 + 0.4 / 0.5, rel=1e-15)
    # Never outside: settled from the first sample.
    assert settling_info(t, 0.1 * np.ones(5), band=5.0, mode="absolute").settling_time == 0.0
    # Ends outside: not settled.
    info = settling_info(t, [0.0, 1.0, 0.0, 0.0, 0.5])
    assert not info.settled and math.isnan(info.settling_time)
    with pytest.raises(ValueError):
        settling_info([0.0], [1.0])
    with pytest.raises(ValueError):
        settling_info([0.0, 1.0, 2.0], [1.0, 2.0])


def test_absolute_band():
    case = Case.paper().replace(settling=Settling("absolute", 1e-3))
    result = simulate(case, t_eval=np.arange(0.0, 12.0, 5e-4))
    traj = result.trajectory
    assert result.band == 1e-3
    info = settling_info(traj.t, traj.z1, band=1e-3, mode="absolute")
    assert info.settling_time == pytest.approx(result.settling_time, abs=5e-4)
    # A band larger than any displacement: settled at t = 0.
    big = simulate(case.replace(settling=Settling("absolute", 1.0)))
    assert big.settled and big.settling_time == 0.0


@pytest.mark.slow
@pytest.mark.parametrize("model", ["nonlinear", "linear"])
def test_peak_is_the_true_maximum_whatever_the_absolute_band(model):
    """Issue 15, class 5: a band above every displacement (1000 m) settles at t = 0 and
    is certified at once, but the early stop must not end before the peak: the reported
    peak (and its time) is the one a tight band finds, not the first step's 0.2 mm."""
    case = Case.paper().replace(model=model)
    tight = simulate(case.replace(settling=Settling("absolute", 1e-3)))
    for band in (1.0, 1000.0):
        big = simulate(case.replace(settling=Settling("absolute", band)),
                       t_eval=np.linspace(0.0, 0.5, 20001))  # fmt: skip
        traj = big.trajectory
        assert big.settled and big.settling_time == 0.0 and big.certified_time == 0.0
        assert big.peak == pytest.approx(tight.peak, rel=1e-6)
        assert big.t_peak == pytest.approx(tight.t_peak, rel=1e-4)
        assert big.peak >= np.max(np.abs(traj.z1)) * (1 - 1e-9)
    assert tight.peak > 0.04  # 49 mm at 1 N s


def test_trajectory_pass_does_not_change_the_result():
    case = Case.paper()
    r1 = simulate(case)
    r2 = simulate(case, trajectory=True)
    traj = r2.trajectory
    assert r1 == r2
    # Inside the band from the settling time to the end of the default horizon.
    after = traj.t >= r1.settling_time + 1e-9
    assert after.any()
    assert np.all(np.abs(traj.z1[after]) <= r1.band * (1 + 1e-9))
    before = (traj.t < r1.settling_time) & (traj.t > r1.settling_time - 0.2)
    assert np.any(np.abs(traj.z1[before]) > r1.band)


# --------------------------------------------------------------------------------------
# 10. Status of runs that do not settle
# --------------------------------------------------------------------------------------
def _undamped():
    return (
        Case.paper()
        .without_tmd()
        .replace(air_damping=0.0, damping=LinearLaw.constant(0.0), solver=Solver(t_max=20.0))
    )


def test_undamped_case_is_not_settled():
    result = simulate(_undamped())
    assert result.status_code == NOT_SETTLED == 1
    assert not result.settled and not result.failed
    assert math.isnan(result.settling_time)
    assert result.t_end == pytest.approx(20.0, rel=1e-15)
    for name in ("peak", "band", "t_end", "t_peak", "energy_initial", "energy_final"):
        assert math.isfinite(getattr(result, name)), name
    assert result.n_steps > 0 and result.n_fev > result.n_steps
    assert result.energy_final == pytest.approx(result.energy_initial, rel=1e-4)
    # last_reentry is documented as NaN when outside at t_end, else a finite time <= t_end.
    assert math.isnan(result.last_reentry) or result.last_reentry <= result.t_end
    d = result.to_dict()
    assert d["settling_time"] is None
    assert d["settled"] is False and d["status_code"] == 1
    assert d["status"] == result.status == "NOT_SETTLED" and "not settled" in d["message"]
    json.dumps(d, allow_nan=False)  # no NaN left anywhere
    for k, v in d.items():
        assert not (isinstance(v, float) and math.isnan(v)), k


def test_batch_reports_the_same_status():
    res = simulate_batch([_undamped(), Case.paper()])
    assert list(res.status) == [NOT_SETTLED, SETTLED]
    assert math.isnan(res.settling_time[0]) and np.isfinite(res.settling_time[1])
    assert np.all(np.isfinite(res.peak)) and np.all(np.isfinite(res.t_end))


def test_max_steps_reached_is_a_failure():
    result = simulate(Case.paper().replace(solver=Solver(max_steps=10)))
    assert result.status_code == FAILED_MAX_STEPS == 4
    assert result.failed and not result.settled
    assert math.isnan(result.settling_time)
    assert result.n_steps + result.n_rejected == 10
    assert "max_steps" in result.message
    d = result.to_dict()
    assert d["settling_time"] is None and d["status_code"] == 4
    json.dumps(d, allow_nan=False)


def test_pulse_excitation_settles_and_reports_energy_after_pulse():
    ex = Excitation("rectangular", peak_force=5.0, duration=0.2)
    result = simulate(Case.paper().replace(excitation=ex), t_eval=np.array([0.0, 0.2]))
    traj = result.trajectory
    assert result.settled
    assert traj.z1[0] == 0.0 and traj.v1[0] == 0.0  # pulses start from rest
    assert result.energy_initial > 0
