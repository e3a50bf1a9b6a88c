"""Physics of the model: equations of motion against the paper's formulas, the
small-amplitude frequency, energy conservation / dissipation, the linear TMD model
(eigenvalues, Den Hartog) and the symmetry of the workspace.

Truth used here: eqs. (7), (10), (17), (18) with the ERRATA corrections written out
in NumPy in this file, the closed form omega = sqrt(sum(pt/l0) / m_e), the matrix
exponential of eqs. (15)-(16), and Den Hartog's fixed-point theory.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from cdpr_tmd import Case, Excitation, LinearLaw, Solver, simulate, simulate_batch
from cdpr_tmd.model.linear import LinearTMDSystem, den_hartog, linear_parameters
from cdpr_tmd.numerics.codegen import kernel_module
from cdpr_tmd.numerics.engine import pack

NO_CABLE_DAMPING = LinearLaw.constant(0.0)


# --------------------------------------------------------------------------------------
# Helpers: the paper's model written out independently of the package
# --------------------------------------------------------------------------------------
def paper_accel(case: Case, y):
    """[z1', v1', z2', v2'] from eqs. (7), (10), (11), (17), (18) (ERRATA-corrected)."""
    z1, v1, z2, v2 = y
    c = case.cables()
    l0, k, b, pt = c.rest_lengths, c.stiffness, c.damping, c.pretension
    if case.model == "linear":
        f = np.sum(pt / l0) * z1
    else:
        L = np.sqrt(l0**2 + z1**2)
        f = np.sum((k * (L - l0) + pt) * np.sin(np.arctan(z1 / l0)))  # eq. (7)
        f += np.sum(b * z1**2 / (l0**2 + z1**2) * v1)  # eq. (10)
    f += case.air_damping * v1  # eq. (11)
    if case.tmd.enabled:
        ka, ba, ma = case.tmd.stiffness, case.tmd.damping, case.tmd.mass
        ft = ka * (z1 - z2) + ba * (v1 - v2)  # eqs. (17)-(18)
        return np.array([v1, -(f + ft) / case.platform_mass, v2, ft / ma])
    return np.array([v1, -f / case.platform_mass, 0.0, 0.0])


def paper_energy(case: Case, z1, v1, z2, v2):
    """Total mechanical energy (J): ERRATA's cable potential, TMD spring, kinetic."""
    c = case.cables()
    z1 = np.asarray(z1)[..., None]
    L = np.sqrt(c.rest_lengths**2 + z1**2)
    s = L - c.rest_lengths
    if case.model == "linear":
        u = 0.5 * np.sum(c.pretension / c.rest_lengths) * z1[..., 0] ** 2
    else:
        u = np.sum(0.5 * c.stiffness * s**2 + c.pretension * s, axis=-1)
    e = 0.5 * case.platform_mass * np.asarray(v1) ** 2 + u
    if case.tmd.enabled:
        e = e + 0.5 * case.tmd.mass * np.asarray(v2) ** 2
        e = e + 0.5 * case.tmd.stiffness * (z1[..., 0] - np.asarray(z2)) ** 2
    return e


def energies(case, traj):
    return paper_energy(case, traj.z1, traj.v1, traj.z2, traj.v2)


def undamped(case: Case) -> Case:
    """No air, cable or TMD damping."""
    out = case.replace(air_damping=0.0, damping=NO_CABLE_DAMPING)
    return out.with_tmd(damping=0.0) if out.tmd.enabled else out


# --------------------------------------------------------------------------------------
# Equations of motion
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("model", ["nonlinear", "linear"])
@pytest.mark.parametrize("tmd", [True, False])
def test_rhs_matches_paper_equations(model, tmd):
    rng = np.random.default_rng(3)
    base = Case.paper().at_pose(0.2, -0.3).replace(model=model, air_damping=0.11)
    case = base if tmd else base.without_tmd()
    b = pack([case])
    kernel = kernel_module(model)
    p = tuple(float(v) for v in b.params[0])
    for _ in range(30):
        y = rng.normal(size=4) * [0.05, 1.0, 0.08, 1.5]
        if not tmd:
            y[2:] = 0.0
        state = tuple(float(v) for v in y)
        dy = np.array(kernel.rhs_row(0.0, state, p, 0.0, b.table[0]))
        np.testing.assert_allclose(dy, paper_accel(case, y), rtol=1e-12, atol=1e-12)
        e = kernel.energy_row(state, p, b.table[0])
        assert e == pytest.approx(float(paper_energy(case, *y)), rel=1e-12)


# --------------------------------------------------------------------------------------
# 3. Small-amplitude limit of the nonlinear model
# --------------------------------------------------------------------------------------
def upward_zero_crossings(t, z):
    i = np.nonzero((z[:-1] < 0.0) & (z[1:] >= 0.0))[0]
    return t[i] - z[i] * (t[i + 1] - t[i]) / (z[i + 1] - z[i])


@pytest.mark.slow
@pytest.mark.parametrize("pose", [(0.0, 0.0), (0.25, -0.3)])
def test_small_amplitude_frequency(pose):
    """Nonlinear model, all damping off, no TMD, impulse 1e-4 N s: the period measured
    from 120 upward zero crossings (linear interpolation on 200 samples per period,
    least-squares slope of crossing time vs index) equals 2 pi / sqrt(sum(pt/l0) / m_e).

    The amplitude is ~6e-6 m, so the cubic stiffening shifts the frequency by ~1e-9
    (Duffing, 3/8 k3 A^2 / k1); atol is lowered to 1e-16 to match that amplitude."""
    case = undamped(Case.paper().without_tmd().at_pose(*pose)).replace(
        excitation=Excitation("impulse", 1e-4), solver=Solver(t_max=10.0, rtol=1e-10, atol=1e-16)
    )
    l0 = case.rest_lengths()
    omega = math.sqrt(np.sum(50.0 / l0) / case.platform_mass)  # closed form, pt = 50 N
    period = 2 * math.pi / omega
    n_periods = 120
    t = np.linspace(0.0, n_periods * period, n_periods * 200 + 1)
    result = simulate(case, t_eval=t)
    traj = result.trajectory
    assert (
        result.status == "NOT_SETTLED" and result.status_code == 1
    )  # never settles without damping
    tc = upward_zero_crossings(t, traj.z1)
    assert tc.size >= n_periods - 1
    measured = np.polyfit(np.arange(tc.size), tc, 1)[0]
    rel = measured / period - 1.0
    print(
        f"\nsmall-amplitude period at {pose}: {measured:.12f} s vs {period:.12f} s, rel {rel:.2e}"
    )
    assert abs(rel) < 1e-4
    # Linear amplitude v0 / omega as a second check of the stiffness.
    assert np.max(np.abs(traj.z1)) == pytest.approx(1e-4 / omega, rel=1e-4)


# --------------------------------------------------------------------------------------
# 4. Energy
# --------------------------------------------------------------------------------------
def test_energy_conserved_without_damping():
    """All damping zero, paper TMD present, paper impulse (1 N s, |z1| ~ 5 cm: strongly
    nonlinear).  Tolerances rtol 1e-11 / atol 1e-14; the relative drift of the total
    energy over 100 platform periods must stay below 1e-8 (measured ~1e-9)."""
    case = undamped(Case.paper()).replace(solver=Solver(t_max=50.0, rtol=1e-11, atol=1e-14))
    assert case.tmd.enabled and case.tmd.damping == 0.0
    period = 2 * math.pi / case.natural_frequency()
    t = np.linspace(0.0, 100 * period, 20001)
    result = simulate(case, t_eval=t)
    traj = result.trajectory
    e = energies(case, traj)
    e0 = case.excitation.impulse**2 / (2 * case.platform_mass)  # 0.5 J after the impulse
    assert e[0] == pytest.approx(e0, rel=1e-15)
    assert result.energy_initial == pytest.approx(e0, rel=1e-15)
    drift = np.max(np.abs(e - e0)) / e0
    print(f"\nenergy drift over 100 periods (rtol 1e-11, atol 1e-14): {drift:.2e}")
    assert drift < 1e-8
    # The TMD does move (energy is exchanged, not trivially conserved).
    assert np.max(np.abs(traj.z2)) > 0.01


@pytest.mark.parametrize(
    "variant",
    ["paper", "no_tmd", "cable_damping_only", "tmd_damping_only"],
)
def test_energy_never_increases_with_damping(variant):
    """Energy of the dense output sampled every 0.5 ms over 20 s never increases by more
    than 1e-12 E0 between samples (rtol 1e-11, atol 1e-14; the dense output's own error
    is far below that at these tolerances)."""
    case = Case.paper()
    if variant == "no_tmd":
        case = case.without_tmd()
    elif variant == "cable_damping_only":
        case = case.replace(air_damping=0.0).with_tmd(damping=0.0)
    elif variant == "tmd_damping_only":
        case = case.replace(air_damping=0.0, damping=NO_CABLE_DAMPING)
    case = case.replace(solver=Solver(t_max=30.0, rtol=1e-11, atol=1e-14))
    t = np.linspace(0.0, 20.0, 40001)
    result = simulate(case, t_eval=t)
    traj = result.trajectory
    e = energies(case, traj)
    e0 = e[0]
    assert np.max(np.diff(e)) <= 1e-12 * e0
    assert e[-1] < e0  # and it does decrease
    assert result.energy_final <= result.energy_initial


# --------------------------------------------------------------------------------------
# Linear model (eqs. 15-16)
# --------------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("tmd", [True, False])
def test_linear_model_simulation_matches_matrix_exponential(tmd):
    case = Case.paper().replace(model="linear", solver=Solver(rtol=1e-10, atol=1e-13))
    if not tmd:
        case = case.without_tmd()
    t = np.linspace(0.0, 5.0, 501)
    traj = simulate(case, t_eval=t).trajectory
    exact = linear_parameters(case).impulse_response(t, case.excitation.impulse)
    scale = np.max(np.abs(exact[:, 0]))
    np.testing.assert_allclose(traj.z1, exact[:, 0], rtol=0, atol=1e-7 * scale)
    np.testing.assert_allclose(traj.z2, exact[:, 2], rtol=0, atol=1e-7 * scale)


def test_linear_parameters_of_the_paper_case():
    lp = linear_parameters(Case.paper())
    assert lp.k_e == pytest.approx(4 * 50.0 / (0.45 * math.sqrt(2)), rel=1e-14)
    assert (lp.m_e, lp.b_e, lp.m_a, lp.k_a) == (1.0, Case.paper().air_damping, 0.057, 22.6)
    # Without TMD: eigenvalues of m x'' + b x' + k x = 0 in closed form.
    lp1 = linear_parameters(Case.paper().without_tmd())
    sig = lp1.b_e / (2 * lp1.m_e)
    wd = math.sqrt(lp1.k_e / lp1.m_e - sig**2)
    lam = lp1.eigenvalues()
    np.testing.assert_allclose(np.sort_complex(lam), [-sig - 1j * wd, -sig + 1j * wd], rtol=1e-13)
    assert lp1.slowest_decay_rate() == pytest.approx(sig, rel=1e-13)


@pytest.mark.slow
def test_eigenvalues_match_simulated_decay():
    """Linear model with the paper TMD: the late-time log envelope of the |z1| peaks
    decays at the slowest rate -max Re(lambda) of eqs. (15)-(16), and the peaks are
    spaced by pi / Im(lambda) of that mode.  Peaks are refined by a parabola through
    log|z1| on a 0.1 ms grid.  The fast mode's relative weight after 8 s is
    exp(-(2.00-0.34) 8) ~ 2e-6, so the fit is essentially exact; the 1e-3 tolerance
    only leaves room for peak refinement."""
    case = Case.paper().replace(model="linear", solver=Solver(rtol=1e-11, atol=1e-16))
    lp = linear_parameters(case)
    lam = lp.eigenvalues()
    rates = -lam.real
    assert rates.max() / rates.min() > 3  # well-separated modes (precondition)
    slow = lam[np.argmin(rates)]
    t = np.linspace(0.0, 20.0, 200001)
    traj = simulate(case, t_eval=t).trajectory
    a = np.abs(traj.z1)
    i = np.nonzero((a[1:-1] > a[:-2]) & (a[1:-1] >= a[2:]))[0] + 1
    la, lb, lc = np.log(a[i - 1]), np.log(a[i]), np.log(a[i + 1])
    d = 0.5 * (la - lc) / (la - 2 * lb + lc)
    tp = t[i] + d * (t[1] - t[0])
    lp_ = lb - 0.25 * (la - lc) * d
    late = tp > 8.0
    assert late.sum() > 40
    rate = -np.polyfit(tp[late], lp_[late], 1)[0]
    print(
        f"\nslowest decay rate: fit {rate:.8f} 1/s, eigenvalue {lp.slowest_decay_rate():.8f} 1/s"
    )
    assert rate == pytest.approx(lp.slowest_decay_rate(), rel=1e-3)
    assert math.pi / np.mean(np.diff(tp[late])) == pytest.approx(abs(slow.imag), rel=1e-3)


def _receptance_peaks(sys: LinearTMDSystem, w):
    r = sys.receptance(w)
    i = np.nonzero((r[1:-1] > r[:-2]) & (r[1:-1] >= r[2:]))[0] + 1
    return r[i]


def test_den_hartog_fixed_points_have_equal_height():
    """Fixed-point theory: with f = omega_a / omega_e = 1 / (1 + mu) the receptance
    curves of every TMD damping cross at two frequencies of equal height
    sqrt(1 + 2/mu) / k_e (undamped structure).  This checks den_hartog's frequency
    tuning and LinearTMDSystem.receptance independently of the damping formula."""
    me, ke = 1.0, 314.2696805
    for mu in (0.02, 0.057, 0.2):
        dh = den_hartog(me, ke, mu * me)
        assert dh.frequency_ratio == pytest.approx(1 / (1 + mu), rel=1e-15)
        assert dh.stiffness == pytest.approx(mu * me * ke / (1 + mu) ** 2, rel=1e-13)
        s1 = LinearTMDSystem(me, ke, 0.0, mu * me, dh.stiffness, 0.3 * dh.damping)
        s2 = LinearTMDSystem(me, ke, 0.0, mu * me, dh.stiffness, 3.0 * dh.damping)
        w0 = math.sqrt(ke / me)
        w = np.linspace(0.6, 1.4, 4001) * w0
        diff = s1.receptance(w) - s2.receptance(w)
        idx = np.nonzero(np.sign(diff[:-1]) != np.sign(diff[1:]))[0]
        assert idx.size == 2
        heights = []
        for j in idx:

            def gap(x, s1=s1, s2=s2):
                return float(s1.receptance(x) - s2.receptance(x))

            wc = brentq(gap, w[j], w[j + 1], xtol=1e-13)
            heights.append(float(s1.receptance(wc)))
        np.testing.assert_allclose(np.array(heights) * ke, math.sqrt(1 + 2 / mu), rtol=1e-7)


@pytest.mark.parametrize(
    "mu",
    [
        0.01,
        0.057,
        0.1,
        0.2,
        0.5,
    ],
)
def test_den_hartog_equal_peaks(mu):
    """With Den Hartog's tuning and damping, the two receptance peaks of the undamped
    structure are equal (to 3 %) and close (3 %) to the fixed-point height
    sqrt(1 + 2/mu) / k_e.  With the textbook damping the peaks agree to < 0.4 % up to
    mu = 0.5, so 3 % leaves room only for the approximation in Den Hartog's damping."""
    me, ke = 1.0, 314.2696805
    dh = den_hartog(me, ke, mu * me)
    sys = LinearTMDSystem(me, ke, 0.0, mu * me, dh.stiffness, dh.damping)
    w = np.linspace(0.4, 1.6, 240001) * math.sqrt(ke / me)
    peaks = _receptance_peaks(sys, w)
    assert peaks.size == 2
    print(
        f"\nDen Hartog mu={mu}: peaks * k_e = {peaks * ke}, "
        f"fixed points {math.sqrt(1 + 2 / mu):.5f}"
    )
    assert peaks[0] == pytest.approx(peaks[1], rel=0.03)
    np.testing.assert_allclose(peaks * ke, math.sqrt(1 + 2 / mu), rtol=0.03)


def test_den_hartog_rejects_bad_input():
    with pytest.raises(ValueError):
        den_hartog(1.0, 300.0, 0.0)
    with pytest.raises(ValueError):
        den_hartog(0.0, 300.0, 0.05)


# --------------------------------------------------------------------------------------
# 9. Workspace symmetry
# --------------------------------------------------------------------------------------
@pytest.mark.slow
def test_workspace_symmetry_of_settling_time():
    """The square robot is symmetric under x -> -x, y -> -y (and x <-> y): the settling
    times of mirrored poses agree to rounding (the cable order only changes the order of
    a floating-point sum)."""
    base = Case.paper()
    poses = [(0.1, -0.2), (0.3, -0.35), (0.25, 0.05), (0.42, -0.1)]
    cases = []
    for case in (base, base.without_tmd()):
        for x, y in poses:
            cases += [case.at_pose(a, b) for a, b in ((x, y), (-x, y), (x, -y), (-x, -y), (y, x))]
    res = simulate_batch(cases)
    assert np.all(res.settled)
    ts = res.settling_time.reshape(-1, 5)
    spread = (ts.max(axis=1) - ts.min(axis=1)) / ts.mean(axis=1)
    print(f"\nsymmetry: max relative spread of settling times {spread.max():.1e}")
    assert np.all(spread < 1e-9)
    # Distinct poses are not trivially equal (the test can fail).
    assert np.unique(np.round(ts[:, 0], 6)).size == ts.shape[0]
    # The single-case API gives the batch's numbers.
    one = simulate(cases[7])
    assert one.settling_time == pytest.approx(res.settling_time[7], rel=1e-12)
