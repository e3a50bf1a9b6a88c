"""The linearisation's eigenvalues and damping ratios, the closed-form TMD tunings
against numerical optima of the same linear criteria (undamped primary, where the
closed forms are exact or, for Den Hartog, a known approximation), and the criteria
themselves against independent computations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad, simpson
from scipy.optimize import minimize

from cdpr_tmd import Case
from cdpr_tmd.model.linear import LinearTMDSystem, den_hartog, linear_parameters
from cdpr_tmd.model.tunings import (
    CLOSED_FORM_OF,
    CRITERIA,
    closed_form_tunings,
    criterion_value,
    den_hartog_tuning,
    h2_tuning,
    impulse_h2,
    max_decay_tuning,
    nishihara_asami_tuning,
    optimal_tuning,
    peak_receptance,
    refined_max_decay_tuning,
    tuning_from_ratios,
)

M_E, K_E = 1.0, 314.0  # about the paper's centre pose (k_e = 314.27 N/m)
MASS_RATIOS = (0.01, 0.05, 0.15)


def _structure(b_e: float = 0.0, mu: float = 0.05) -> LinearTMDSystem:
    return LinearTMDSystem(M_E, K_E, b_e, mu * M_E)


# --- eigenvalues and damping ratios ------------------------------------------------------


def test_eigenvalues_without_tmd_are_the_2x2_closed_form():
    """m x'' + b x' + k x = 0: lambda = -b/(2m) +- i sqrt(k/m - (b/2m)^2)."""
    s = LinearTMDSystem(2.0, 500.0, 3.0)
    sig = 3.0 / (2 * 2.0)
    wd = math.sqrt(500.0 / 2.0 - sig**2)
    np.testing.assert_allclose(np.sort_complex(s.eigenvalues()), [-sig - 1j * wd, -sig + 1j * wd],
                               rtol=1e-13)  # fmt: skip
    assert s.natural_frequency() == pytest.approx(math.sqrt(250.0), rel=1e-15)


def test_damping_ratio_of_a_known_oscillator():
    """zeta = b / (2 sqrt(k m)) for the oscillator alone; 1 for an over-damped one."""
    for zeta in (0.0, 0.01, 0.3, 0.99):
        s = LinearTMDSystem(1.5, 200.0, 2 * zeta * math.sqrt(200.0 * 1.5))
        np.testing.assert_allclose(s.damping_ratios(), [zeta, zeta], atol=1e-14)
    over = LinearTMDSystem(1.0, 1.0, 5.0)
    np.testing.assert_allclose(over.damping_ratios(), [1.0, 1.0], rtol=1e-14)


def test_eigenvalues_with_tmd_are_roots_of_the_characteristic_polynomial():
    """det(s^2 M + s C + K) of eqs. (15)-(16), expanded by hand."""
    me, ke, be, ma, ka, ba = 1.0, 314.0, 0.05, 0.057, 16.0, 0.27
    s = LinearTMDSystem(me, ke, be, ma, ka, ba)
    poly = [
        me * ma,
        me * ba + ma * (be + ba),
        me * ka + ma * (ke + ka) + be * ba,
        be * ka + ke * ba,
        ke * ka,
    ]
    np.testing.assert_allclose(np.sort_complex(s.eigenvalues()), np.sort_complex(np.roots(poly)),
                               rtol=1e-12)  # fmt: skip
    assert s.damping_ratios().shape == (4,)
    assert np.all((s.damping_ratios() > 0) & (s.damping_ratios() < 1))


def test_linear_parameters_frequency_at_the_paper_centre():
    lp = linear_parameters(Case.paper())
    assert lp.natural_frequency() == pytest.approx(math.sqrt(200 / (0.45 * math.sqrt(2))),
                                                   rel=1e-14)  # fmt: skip
    assert lp.natural_frequency() == pytest.approx(Case.paper().natural_frequency(), rel=1e-15)


# --- the criteria ------------------------------------------------------------------------


def test_peak_receptance_matches_a_dense_frequency_grid():
    s = LinearTMDSystem(1.0, 314.0, 0.048, 0.057, 16.0, 0.27)
    peak, w_peak = peak_receptance(s)
    w = np.linspace(1.0, 40.0, 400001)
    r = s.receptance(w)
    assert peak == pytest.approx(r.max(), rel=1e-7)
    assert peak >= r.max() * (1 - 1e-12)  # exact: never below a sampled value
    assert w_peak == pytest.approx(w[np.argmax(r)], abs=2e-4)
    # Without TMD: 1 / (b w_d') at w = sqrt(k/m - b^2 / (2 m^2)).
    o = s.without_tmd()
    expect = 1.0 / math.sqrt(o.b_e**2 * o.k_e / o.m_e - o.b_e**4 / (4 * o.m_e**2))
    assert peak_receptance(o)[0] == pytest.approx(expect, rel=1e-10)
    assert math.isinf(peak_receptance(_structure(0.0).with_tmd(0.05, 15.0, 0.0))[0])


@pytest.mark.slow
def test_impulse_h2_matches_quadrature_and_the_oscillator_formula():
    o = LinearTMDSystem(1.0, 314.0, 0.5)
    assert impulse_h2(o) == pytest.approx(1.0 / (2 * 0.5 * 314.0), rel=1e-12)  # 1 / (2 b k)
    s = LinearTMDSystem(1.0, 314.0, 0.0, 0.05, 15.0, 0.3)
    t = np.linspace(0.0, 40.0, 8001)
    x1 = s.impulse_response(t, 1.0)[:, 0]
    assert abs(x1[-1]) < 1e-12 * np.abs(x1).max()  # decayed: the tail is negligible
    numeric = simpson(x1**2, x=t)
    assert impulse_h2(s) == pytest.approx(numeric, rel=1e-5)
    assert math.isinf(impulse_h2(_structure(0.0).without_tmd()))


def test_impulse_h2_equals_the_frequency_integral():
    """Parseval: integral x1^2 dt = (1/pi) integral_0^inf |X1/F|^2 d omega."""
    s = LinearTMDSystem(1.0, 314.0, 0.02, 0.05, 15.0, 0.3)
    val, _ = quad(lambda w: s.receptance(np.array([w]))[0] ** 2, 0, np.inf, limit=500,
                  points=None)  # fmt: skip
    assert impulse_h2(s) == pytest.approx(val / math.pi, rel=1e-6)


# --- the closed forms --------------------------------------------------------------------


def test_tuning_from_ratios_definitions():
    t = tuning_from_ratios(2.0, 800.0, 0.1, 0.9, 0.2, name="x", criterion="h2")
    w_e = 20.0
    assert t.stiffness == pytest.approx(0.1 * (0.9 * w_e) ** 2, rel=1e-15)
    assert t.damping == pytest.approx(2 * 0.2 * 0.1 * 0.9 * w_e, rel=1e-15)
    assert t.mass_ratio == pytest.approx(0.05)
    assert t.damping / (2 * math.sqrt(t.stiffness * 0.1)) == pytest.approx(0.2, rel=1e-14)


@pytest.mark.parametrize("mu", MASS_RATIOS)
def test_closed_form_values(mu):
    dh, h2, md = (f(M_E, K_E, mu * M_E) for f in (den_hartog_tuning, h2_tuning, max_decay_tuning))
    assert dh.frequency_ratio == pytest.approx(1 / (1 + mu), rel=1e-15)
    # Den Hartog's ratio relative to w_e is sqrt(3 mu / (8 (1 + mu)^3)).
    assert dh.frequency_ratio * dh.damping_ratio == pytest.approx(
        math.sqrt(3 * mu / (8 * (1 + mu) ** 3)), rel=1e-14
    )
    old = den_hartog(M_E, K_E, mu * M_E)  # the earlier function agrees
    assert (dh.stiffness, dh.damping) == pytest.approx((old.stiffness, old.damping), rel=1e-14)
    assert h2.frequency_ratio == pytest.approx(math.sqrt(1 + mu / 2) / (1 + mu), rel=1e-15)
    assert md.damping_ratio == pytest.approx(math.sqrt(mu / (1 + mu)), rel=1e-15)
    assert set(closed_form_tunings(M_E, K_E, mu)) == {"den_hartog", "h2", "max_decay"}


@pytest.mark.parametrize("mu", MASS_RATIOS)
def test_max_decay_closed_form_coalesces_the_eigenvalues(mu):
    """At f = 1/(1+mu), zeta_a = sqrt(mu/(1+mu)) the four eigenvalues form one double pair,
    decay rate (w_e/2) sqrt(mu/(1+mu)), |lambda| = w_e / sqrt(1+mu)."""
    s0 = _structure(0.0, mu)
    lam = max_decay_tuning(M_E, K_E, mu * M_E).applied_to(s0).eigenvalues()
    w_e = math.sqrt(K_E / M_E)
    # A double eigenvalue is computed to about sqrt(machine epsilon) relative.
    np.testing.assert_allclose(-lam.real, 0.5 * w_e * math.sqrt(mu / (1 + mu)), rtol=1e-6)
    np.testing.assert_allclose(np.abs(lam), w_e / math.sqrt(1 + mu), rtol=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("mu", MASS_RATIOS)
def test_h2_closed_form_is_the_numerical_optimum(mu):
    s0 = _structure(0.0, mu)
    cf = h2_tuning(M_E, K_E, mu * M_E)
    opt = optimal_tuning(s0, "h2")
    assert opt.frequency_ratio == pytest.approx(cf.frequency_ratio, rel=1e-6)
    assert opt.damping_ratio == pytest.approx(cf.damping_ratio, rel=1e-5)
    assert opt.value == pytest.approx(impulse_h2(cf.applied_to(s0)), rel=1e-10)
    assert opt.value <= impulse_h2(cf.applied_to(s0)) * (1 + 1e-12)


@pytest.mark.parametrize("mu", MASS_RATIOS)
def test_max_decay_closed_form_is_the_numerical_optimum(mu):
    s0 = _structure(0.0, mu)
    cf = max_decay_tuning(M_E, K_E, mu * M_E)
    opt = optimal_tuning(s0, "max_decay")
    assert opt.frequency_ratio == pytest.approx(cf.frequency_ratio, rel=1e-6)
    assert opt.damping_ratio == pytest.approx(cf.damping_ratio, rel=1e-6)
    exact_rate = 0.5 * math.sqrt(K_E / M_E) * math.sqrt(mu / (1 + mu))
    assert opt.value == pytest.approx(exact_rate, rel=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("mu", MASS_RATIOS)
def test_den_hartog_is_close_to_the_numerical_h_infinity_optimum(mu):
    """Den Hartog's fixed-point tuning is not the exact H-infinity optimum: its peak is
    within 0.1 % of the optimal one (7e-6, 8e-5, 4e-4 at mu = 0.01, 0.05, 0.15); the
    exact optimum is Nishihara & Asami's closed form (f to 1e-6, zeta_a to 1e-5)."""
    s0 = _structure(0.0, mu)
    cf = den_hartog_tuning(M_E, K_E, mu * M_E)
    opt = optimal_tuning(s0, "h_infinity")
    peak_cf = peak_receptance(cf.applied_to(s0))[0]
    assert opt.value <= peak_cf
    assert peak_cf / opt.value - 1 < 1e-3
    assert opt.frequency_ratio == pytest.approx(cf.frequency_ratio, rel=1e-4)
    assert opt.damping_ratio == pytest.approx(cf.damping_ratio, rel=1e-2)
    na = nishihara_asami_tuning(M_E, K_E, mu * M_E)
    assert opt.frequency_ratio == pytest.approx(na.frequency_ratio, rel=1e-6)
    assert opt.damping_ratio == pytest.approx(na.damping_ratio, rel=1e-5)
    assert opt.value == pytest.approx(peak_receptance(na.applied_to(s0))[0], rel=1e-9)


@pytest.mark.slow
def test_numerical_optima_with_primary_damping_beat_the_closed_forms():
    """For b_e > 0 the closed forms are no longer optimal; the numerical optimum is at
    least as good, and differs."""
    s = _structure(b_e=0.5, mu=0.05)  # primary damping ratio 1.4 %
    for crit in CRITERIA:
        cf = closed_form_tunings(M_E, K_E, 0.05)[CLOSED_FORM_OF[crit]]
        opt = optimal_tuning(s, crit)
        v_cf = criterion_value(cf.applied_to(s), crit)
        if crit == "max_decay":
            assert opt.value >= v_cf * (1 - 1e-7)
        else:
            assert opt.value <= v_cf
        # The optimum moves: frequency ratio -0.46 %, -0.15 %, -0.31 % here.
        assert abs(opt.frequency_ratio / cf.frequency_ratio - 1) > 1e-3


@pytest.mark.slow
def test_numerical_h2_optimum_against_an_independent_search():
    """Another optimiser (Powell) on the H2 integral from another start agrees."""
    s0 = _structure(0.02, 0.1)
    w_e = math.sqrt(K_E / M_E)

    def j(x):
        f, z = np.exp(x)
        return impulse_h2(s0.with_tmd(0.1, 0.1 * (f * w_e) ** 2, 2 * z * 0.1 * f * w_e))

    ref = minimize(j, [0.0, math.log(0.3)], method="Powell",
                   options={"xtol": 1e-10, "ftol": 1e-14})  # fmt: skip
    opt = optimal_tuning(s0, "h2")
    assert opt.frequency_ratio == pytest.approx(math.exp(ref.x[0]), rel=1e-5)
    assert opt.value == pytest.approx(ref.fun, rel=1e-9)


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="m_a > 0"):
        h2_tuning(1.0, 300.0, 0.0)
    with pytest.raises(ValueError, match="criterion"):
        optimal_tuning(_structure(), "h3")
    with pytest.raises(ValueError, match="criterion"):
        criterion_value(_structure(), "h3")


# --- the maximum-decay tuning refined for a damped primary --------------------------------


def _grid_max_decay(system: LinearTMDSystem, f0: float, z0: float, span: float, n: int):
    """Brute force: the largest slowest decay rate on an n x n grid of (f, zeta_a) within
    ``+- span`` (relative) of (f0, z0), and where (the state matrices of eqs. 15-16 built
    here, their eigenvalues in one stacked call)."""
    me, ke, be, ma = system.m_e, system.k_e, system.b_e, system.m_a
    w_e = math.sqrt(ke / me)
    ff, zz = np.meshgrid(np.linspace(f0 * (1 - span), f0 * (1 + span), n),
                         np.linspace(z0 * (1 - span), z0 * (1 + span), n))  # fmt: skip
    ka = ma * (ff.ravel() * w_e) ** 2
    ba = 2 * zz.ravel() * ma * ff.ravel() * w_e
    a = np.zeros((ka.size, 4, 4))
    a[:, 0, 1] = a[:, 2, 3] = 1.0
    a[:, 1, 0], a[:, 1, 1] = -(ke + ka) / me, -(be + ba) / me
    a[:, 1, 2], a[:, 1, 3] = ka / me, ba / me
    a[:, 3, 0], a[:, 3, 1], a[:, 3, 2], a[:, 3, 3] = ka / ma, ba / ma, -ka / ma, -ba / ma
    rate = -np.linalg.eigvals(a).real.max(axis=1)
    j = int(np.argmax(rate))
    return float(rate[j]), float(ff.ravel()[j]), float(zz.ravel()[j])


@pytest.mark.slow
def test_refined_max_decay_is_the_brute_force_maximum():
    """With the primary damped (b_e = 0.048 N s/m, the paper's b_r) the closed form is
    not the maximum of min(-Re lambda); the refinement is, against a grid search refined
    twice around its own best point (no use of the refinement's answer).  The maximum
    is a sharp ridge (coalescing eigenvalues), so the grids approach it from below."""
    s = _structure(b_e=0.048, mu=0.057)
    closed = max_decay_tuning(M_E, K_E, 0.057)
    ref = refined_max_decay_tuning(s)
    rate_closed = closed.applied_to(s).slowest_decay_rate()
    r, f, z = _grid_max_decay(s, closed.frequency_ratio, closed.damping_ratio, 0.05, 201)
    for span in (1e-3, 5e-5):  # about two steps of the previous grid
        r, f, z = _grid_max_decay(s, f, z, span, 101)
    assert ref.criterion == "max_decay" and ref.name == "max_decay_refined"
    assert ref.value == pytest.approx(ref.applied_to(s).slowest_decay_rate(), rel=1e-12)
    assert r <= ref.value * (1 + 1e-7)  # no grid point is better (double root: sqrt(eps))
    assert r >= ref.value * (1 - 3e-3)  # and the grids get close to it
    assert ref.frequency_ratio == pytest.approx(f, rel=3e-4)
    assert ref.damping_ratio == pytest.approx(z, rel=3e-3)
    assert r > rate_closed * 1.02  # the grid beats the closed form: 3 % at b_r
    assert ref.value > rate_closed * 1.03


def test_refined_max_decay_is_the_closed_form_without_primary_damping():
    """At b_e = 0 the refinement is the closed form, and it tends to it as b_e -> 0 (the
    coalescence equation's root, not a special case, at b_e = 1e-9)."""
    for mu in MASS_RATIOS:
        closed = max_decay_tuning(M_E, K_E, mu)
        at0 = refined_max_decay_tuning(_structure(0.0, mu))
        assert (at0.frequency_ratio, at0.damping_ratio) == (closed.frequency_ratio,
                                                             closed.damping_ratio)  # fmt: skip
        near = refined_max_decay_tuning(_structure(1e-9, mu))
        assert near.frequency_ratio == pytest.approx(closed.frequency_ratio, rel=1e-7)
        assert near.damping_ratio == pytest.approx(closed.damping_ratio, rel=1e-6)
