"""The integrator: settling times against an independent SciPy DOP853 solution, the
convergence order of the Dormand-Prince stepper, and convergence in tolerance.

The SciPy reference below shares nothing with the package's integration code: its
right-hand side is written here from eqs. (5), (7), (10), (11), (17), (18) (ERRATA-
corrected), with rest lengths computed here from the anchor points and the cable
laws evaluated here from their slope and intercept.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cdpr_tmd import Case, Excitation, LinearLaw, Solver, simulate, simulate_batch
from cdpr_tmd.model.linear import linear_parameters
from cdpr_tmd.numerics.engine import pack, solve_fixed


# --------------------------------------------------------------------------------------
# Independent reference: SciPy DOP853 on the paper's equations
# --------------------------------------------------------------------------------------
@dataclass
class Reference:
    settling_time: float
    peak: float
    band: float
    margin_before: float  # last extremum outside: |z1| / band - 1
    margin_after: float  # first extremum after T_s: 1 - |z1| / band
    energy_end: float
    u_band: float


def reference_model(case: Case):
    fa = np.array(case.robot.frame_anchors)
    pa = np.array(case.robot.platform_anchors) + [case.x, case.y]
    l0 = np.hypot(*(fa - pa).T)
    k = case.stiffness.slope * l0 + case.stiffness.intercept
    b = case.damping.slope * l0 + case.damping.intercept
    pt = np.array(case.pretension, dtype=float)
    cab = [tuple(map(float, c)) for c in zip(l0, k, b, pt, strict=True)]
    me, br = case.platform_mass, case.air_damping
    tmd = case.tmd.enabled
    ma, ka, ba = case.tmd.mass, case.tmd.stiffness, case.tmd.damping
    ex = case.excitation

    def force(t):
        if ex.kind == "half_sine":
            return ex.peak_force * math.sin(math.pi * t / ex.duration)
        return ex.peak_force  # rectangular

    def rhs(t, y, pulse):
        z1, v1, z2, v2 = y
        zz = z1 * z1
        f = br * v1
        for l, kk, bb, p in cab:
            L = math.sqrt(l * l + zz)
            f += (kk * (L - l) + p) * z1 / L + bb * zz / (l * l + zz) * v1
        fe = force(t) if pulse else 0.0
        if tmd:
            ft = ka * (z1 - z2) + ba * (v1 - v2)
            return [v1, (fe - f - ft) / me, v2, ft / ma]
        return [v1, (fe - f) / me, 0.0, 0.0]

    def potential(z):
        u = 0.0
        for l, kk, _, p in cab:
            s = math.sqrt(l * l + z * z) - l
            u += 0.5 * kk * s * s + p * s
        return u

    def energy(y):
        z1, v1, z2, v2 = y
        e = 0.5 * me * v1 * v1 + potential(z1)
        if tmd:
            e += 0.5 * ma * v2 * v2 + 0.5 * ka * (z1 - z2) ** 2
        return e

    return rhs, potential, energy


def scipy_settling(case: Case, t_end: float) -> Reference:
    """Settling time by DOP853 (rtol 1e-10, atol 1e-14), from scratch.

    Pass 1 locates every extremum of z1 (event v1 = 0) up to ``t_end``; the peak is the
    largest |z1| there.  Pass 2 repeats the integration with events z1 - band and
    z1 + band: a re-entry into the band is z1 falling through +band or rising through
    -band; the settling time is the last re-entry, and no exit may follow it.
    """
    rhs, potential, energy = reference_model(case)
    ex = case.excitation
    opts = dict(method="DOP853", rtol=1e-10, atol=1e-14)
    if ex.kind == "impulse":
        phases = [(0.0, t_end, False)]
        y0 = [0.0, ex.impulse / case.platform_mass, 0.0, 0.0]
    else:
        phases = [(0.0, ex.duration, True), (ex.duration, t_end, False)]
        y0 = [0.0, 0.0, 0.0, 0.0]

    def run(events):
        y = y0
        t_ev = [[] for _ in events]
        y_ev = [[] for _ in events]
        for t0, t1, pulse in phases:
            sol = solve_ivp(lambda t, s, pulse=pulse: rhs(t, s, pulse), (t0, t1), y,
                            events=events, **opts)  # fmt: skip
            assert sol.success, sol.message
            for j in range(len(events)):
                t_ev[j] += list(sol.t_events[j])
                y_ev[j] += list(sol.y_events[j])
            y = sol.y[:, -1]
        return [np.array(v) for v in t_ev], [np.array(v) for v in y_ev], y

    # Pass 1: extrema of z1.
    (te,), (ye,), _ = run([lambda t, y: y[1]])
    ze = ye[:, 0]
    peak = float(np.max(np.abs(ze)))
    band = case.settling.band * peak

    # Pass 2: band crossings.
    up = lambda t, y: y[0] - band  # noqa: E731
    lo = lambda t, y: y[0] + band  # noqa: E731
    (t_up, t_lo), (y_up, y_lo), y_end = run([up, lo])
    v_up, v_lo = y_up[:, 1], y_lo[:, 1]
    entries = np.concatenate([t_up[v_up < 0], t_lo[v_lo > 0]])
    exits = np.concatenate([t_up[v_up > 0], t_lo[v_lo < 0]])
    ts = float(entries.max())
    assert exits.max() < ts, "the reference leaves the band after its last re-entry"

    before = np.abs(ze[te < ts])
    after = np.abs(ze[te > ts])
    return Reference(
        settling_time=ts,
        peak=peak,
        band=band,
        margin_before=float(before[-1] / band - 1.0),
        margin_after=float(1.0 - after.max() / band),
        energy_end=energy(y_end),
        u_band=potential(band),
    )


def comparison_cases() -> list[Case]:
    """Deterministic, varied cases: poses over the workspace (|x|, |y| <= 0.375 m),
    impulses 0.2-2 N s, TMD mass 0.03-0.15 kg tuned within +/-20 % of 1/(1+mu), TMD
    damping 0.1-0.6 N s/m; every third case without TMD (air damping 0.4-1.5 N s/m so
    that it settles within 40 s); plus Table I laws, unequal pretensions and pulses."""
    rng = np.random.default_rng(1)
    base = Case.paper()
    cases = []
    for j in range(21):
        x, y = rng.uniform(-0.375, 0.375, size=2)
        impulse = rng.uniform(0.2, 2.0)
        if j % 3 == 0:
            c = base.without_tmd().replace(air_damping=rng.uniform(0.4, 1.5))
        else:
            ma = rng.uniform(0.03, 0.15)
            w = base.at_pose(x, y).natural_frequency()
            ka = ma * (w / (1 + ma)) ** 2 * rng.uniform(0.8, 1.2)
            c = base.with_tmd(mass=ma, stiffness=ka, damping=rng.uniform(0.1, 0.6))
            c = c.replace(air_damping=rng.uniform(0.05, 0.5))
        cases.append(c.at_pose(x, y).replace(excitation=Excitation("impulse", impulse)))
    table = dict(stiffness=LinearLaw.constant(12840.0), damping=LinearLaw.constant(0.7148))
    cases.append(base.replace(**table))
    cases.append(base.without_tmd().replace(air_damping=0.8, **table).at_pose(-0.2, 0.1))
    cases.append(base.replace(pretension=(30.0, 45.0, 60.0, 80.0)).at_pose(0.15, 0.3))
    cases.append(base.replace(excitation=Excitation("half_sine", peak_force=20.0, duration=0.05)))
    cases.append(
        base.without_tmd()
        .replace(
            air_damping=0.6, excitation=Excitation("rectangular", peak_force=5.0, duration=0.2)
        )
        .at_pose(0.3, -0.05)
    )
    return cases


@pytest.mark.slow
def test_settling_times_agree_with_scipy_dop853():
    cases = comparison_cases()
    assert len(cases) >= 20
    assert sum(c.tmd.enabled for c in cases) >= 10 and sum(not c.tmd.enabled for c in cases) >= 7
    res = simulate_batch(cases)
    assert np.all(res.settled)
    diffs = []
    for i, case in enumerate(cases):
        r = res[i]
        assert r.settling_time < 40.0  # keeps the reference fast
        # Integrate the reference 3 s (>= 8 periods) past the engine's early stop.
        ref = scipy_settling(case, r.t_end + 3.0)
        # Preconditions: the case is well conditioned (the last extremum outside the
        # band and the first one inside are not within 0.1 % of the band), so both
        # integrators must pick the same half-period.
        assert ref.margin_before > 1e-3 and ref.margin_after > 1e-3, (i, ref)
        # The engine's stop rule, checked on the reference: E < U(band) at the end
        # means |z1| can never exceed the band again.
        assert ref.energy_end < ref.u_band
        assert r.peak == pytest.approx(ref.peak, rel=1e-6)
        assert r.band == pytest.approx(ref.band, rel=1e-6)
        diffs.append(r.settling_time - ref.settling_time)
    diffs = np.array(diffs)
    print(f"\n{len(cases)} cases: max |T_s(engine) - T_s(DOP853)| = {np.abs(diffs).max():.2e} s")
    np.testing.assert_array_less(np.abs(diffs), 1e-3)


# --------------------------------------------------------------------------------------
# 6. Convergence order of the fixed-step Dormand-Prince stepper
# --------------------------------------------------------------------------------------
@pytest.mark.slow
def test_fixed_step_convergence_order_is_five():
    """Linear model with the paper TMD (4 states, two modes), integrated to t = 5 s
    (~13 periods) with n equal DP5 steps, against the matrix exponential.  n = 707 to
    4000 (omega h ~ 0.15 to 0.03) is in the asymptotic range (at t = 2 s and n < 400
    the observed order overshoots to 6-7 because of error cancellation between the
    modes) and the errors (~5e-7 to ~1e-11) are far above round-off (~1e-14)."""
    case = Case.paper().replace(model="linear")
    b = pack([case])
    t1 = 5.0
    exact = linear_parameters(case).impulse_response([t1], case.excitation.impulse)[0]
    ns = np.array([707, 1000, 1414, 2000, 2828, 4000])
    errs = []
    for n in ns:
        y = solve_fixed(b, t1, int(n))
        errs.append(np.linalg.norm(y - exact) / np.linalg.norm(exact))
    errs = np.array(errs)
    assert errs.min() > 1e-12  # above round-off
    order = -np.polyfit(np.log(ns), np.log(errs), 1)[0]
    local = -np.diff(np.log(errs)) / np.diff(np.log(ns))
    print(f"\nDP5 fixed-step errors {errs}, fitted order {order:.3f}, local {np.round(local, 3)}")
    assert order == pytest.approx(5.0, abs=0.2)
    assert np.all(np.abs(local - 5.0) < 0.3)


@pytest.mark.slow
def test_fixed_step_single_step_matches_taylor_on_linear_test_problem():
    """One DP5 step on x'' = -w^2 x: its local error is O(h^6), checked by halving h."""
    case = Case.paper().without_tmd().replace(model="linear", air_damping=0.0)
    b = pack([case])
    w = case.natural_frequency()
    errs = []
    for h in (0.02, 0.01):
        y = solve_fixed(b, h, 1)
        exact = np.array([math.sin(w * h) / w, math.cos(w * h)])
        errs.append(np.abs(y[:2] - exact).max())
    assert math.log2(errs[0] / errs[1]) == pytest.approx(6.0, abs=0.3)


# --------------------------------------------------------------------------------------
# 11. Convergence in tolerance: the defaults are converged
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("tmd", [True, False], ids=["tmd", "no_tmd"])
def test_default_tolerances_are_converged(tmd):
    case = Case.paper() if tmd else Case.paper().without_tmd()
    default = case.solver
    tight = Solver(t_max=default.t_max, rtol=1e-11, atol=1e-14)
    brief = Solver(t_max=default.t_max, rtol=1e-8, atol=1e-11)
    r_def = simulate(case)
    r_brief = simulate(case.replace(solver=brief))
    r_tight = simulate(case.replace(solver=tight))
    assert r_def.settled and r_brief.settled and r_tight.settled
    print(
        f"\n{'TMD' if tmd else 'no TMD'}: T_s = {r_def.settling_time:.9f} s (defaults rtol "
        f"{default.rtol:g}, atol {default.atol:g}), {r_brief.settling_time:.9f} s (1e-8/1e-11), "
        f"{r_tight.settling_time:.9f} s (1e-11/1e-14)"
    )
    assert abs(r_def.settling_time - r_tight.settling_time) < 1e-4
    assert abs(r_brief.settling_time - r_tight.settling_time) < 1e-4
    assert r_def.peak == pytest.approx(r_tight.peak, rel=1e-6)
    # Tighter tolerance means more steps (the tolerance is actually used).
    assert r_tight.n_steps > 2 * r_brief.n_steps


@pytest.mark.parametrize("impulse", [1e-6, 1e-3, 10.0])
@pytest.mark.parametrize("tmd", [False, True])
def test_default_tolerances_hold_for_any_impulse_size(impulse, tmd):
    """solver.atol scales with the excitation: the default tolerances give settling
    times within 1e-3 s of a tight run whatever the impulse (1e-6 to 10 N s)."""
    from cdpr_tmd.model.params import Excitation, Solver

    case = Case.paper().replace(excitation=Excitation("impulse", impulse))
    if not tmd:
        case = case.without_tmd()
    r = simulate(case)
    tight = simulate(case.replace(solver=Solver(rtol=1e-11, atol=1e-14)))
    assert r.settled and tight.settled
    assert abs(r.settling_time - tight.settling_time) < 1e-3
