"""The harmonic-balance solver (:mod:`cdpr_tmd.numerics.harmonic_balance`) against
closed forms (the Duffing oscillator's first-harmonic frequency response, a linear
oscillator's receptance) and against SciPy's ``solve_ivp``."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from cdpr_tmd.model.case import Case
from cdpr_tmd.numerics.harmonic_balance import (
    PeriodicProblem,
    continue_frequency,
    fourier_basis,
)

K, C, ALPHA, F = 1.0, 0.05, 0.5, 0.1  # x'' + C x' + K x + ALPHA x^3 = F cos(w t)
F0, F1 = 0.05, 0.4  # Hz


def duffing(t, y, fe):
    return np.array([y[1], fe - C * y[1] - K * y[0] - ALPHA * y[0] ** 3])


def duffing_scalar(t, y, fe):  # refuses arrays: the solver must loop over the samples
    x, v = float(y[0]), float(y[1])
    return np.array([v, float(fe) - C * v - K * x - ALPHA * x**3])


def first_harmonic_residual(A, w):
    """The closed-form first-harmonic frequency response, ``G(A, w) = 0``."""
    return A**2 * ((K - w**2 + 0.75 * ALPHA * A**2) ** 2 + (C * w) ** 2) - F**2


def omega_plus(A):
    """The larger frequency (rad/s) at which the closed form has amplitude A (NaN if none)."""
    Kn = K + 0.75 * ALPHA * A**2
    b = 2 * Kn - C**2
    disc = b**2 - 4 * (Kn**2 - F**2 / A**2)
    return np.sqrt((b + np.sqrt(disc)) / 2) if disc >= 0 else np.nan


@pytest.fixture(scope="module")
def h1_curve():
    return continue_frequency(PeriodicProblem(duffing, 2, F, 1), F0, F1, step=0.05)


def test_the_fourier_operators_are_exact():
    b = fourier_basis(4)
    assert b.samples == 32
    np.testing.assert_allclose(b.analysis @ b.synthesis, np.eye(9), atol=1e-14)
    # D differentiates: y = 0.3 cos 2t - 0.7 sin 3t -> y' = -0.6 sin 2t - 2.1 cos 3t
    X = np.zeros(9)
    X[2], X[4 + 3] = 0.3, -0.7
    want = -0.6 * np.sin(2 * b.tau) - 2.1 * np.cos(3 * b.tau)
    np.testing.assert_allclose(b.synthesis @ (b.derivative @ X), want, atol=1e-13)
    with pytest.raises(ValueError, match="samples"):
        fourier_basis(5, 10)


def test_duffing_h1_is_the_closed_form_frequency_response(h1_curve):
    cur = h1_curve
    assert cur.complete and len(cur.frequency_hz) > 50
    A = np.hypot(cur.coefficients[:, 1, 0], cur.coefficients[:, 2, 0])
    w = 2 * np.pi * cur.frequency_hz
    # every point, on all three branches, solves the closed form to round-off
    assert np.max(np.abs(first_harmonic_residual(A, w))) < 1e-12
    # with one harmonic and no offset, the largest |x| over a period is A
    np.testing.assert_allclose(cur.amplitude, A, rtol=1e-5)
    assert cur.frequency_hz[0] == F0 and cur.frequency_hz[-1] == pytest.approx(F1, rel=1e-12)


def test_duffing_folds_and_stability_match_the_closed_form(h1_curve):
    cur = h1_curve
    assert len(cur.folds) == 2
    # the closed form's turning points: the local max of omega_+(A) and, below it, the
    # local min (on a fine grid, then refined)
    grid = np.linspace(0.05, 2.0, 40001)
    wp = np.array([omega_plus(a) for a in grid])
    inner = np.arange(1, grid.size - 1)
    peaks = inner[(wp[1:-1] > wp[:-2]) & (wp[1:-1] > wp[2:])]
    dips = inner[(wp[1:-1] < wp[:-2]) & (wp[1:-1] < wp[2:])]
    assert len(peaks) == 1 and len(dips) == 1  # omega_+ falls, rises, falls (then ends)
    k_up, k_lo = int(peaks[0]), int(dips[0])
    h = grid[1] - grid[0]

    def refine(fun, k):
        return minimize_scalar(fun, bounds=(grid[k] - h, grid[k] + h), method="bounded",
                               options={"xatol": 1e-12})  # fmt: skip

    up, lo = refine(lambda a: -omega_plus(a), k_up), refine(omega_plus, k_lo)
    f_up, f_lo = -up.fun / (2 * np.pi), lo.fun / (2 * np.pi)
    got = sorted(d["frequency_hz"] for d in cur.folds)
    assert got[0] == pytest.approx(f_lo, rel=2e-4)
    assert got[1] == pytest.approx(f_up, rel=2e-4)
    # exactly the points between the folds along the curve are unstable
    tw = np.sign(np.gradient(cur.frequency_hz))
    middle = tw < 0
    inner = middle.copy()
    inner[1:-1] = middle[1:-1] & middle[:-2] & middle[2:]  # away from the fold points
    assert not cur.stable[inner].any()
    outer = ~middle
    outer[1:-1] = outer[1:-1] & outer[:-2] & outer[2:]
    assert cur.stable[outer].all()


def _orbit_amplitude(y0, w, periods):
    T = 2 * np.pi / w
    sol = solve_ivp(lambda t, y: duffing(t, y, F * np.cos(w * t)), (0, periods * T), y0,
                    method="DOP853", rtol=1e-11, atol=1e-13, dense_output=True)  # fmt: skip
    t = np.linspace((periods - 1) * T, periods * T, 2001)
    return float(np.abs(sol.sol(t)[0]).max())


@pytest.mark.slow
def test_duffing_h5_orbits_agree_with_solve_ivp():
    cur = continue_frequency(PeriodicProblem(duffing, 2, F, 5), F0, F1, step=0.05)
    H = 5
    # a stable point on the upper branch and one on the unstable branch, at 0.2 Hz
    on = np.flatnonzero(np.abs(cur.frequency_hz - 0.2) < 0.003)
    upper = on[np.argmax(cur.amplitude[on])]
    middle = [k for k in on if not cur.stable[k]]
    assert cur.stable[upper] and middle
    for k, stable in ((upper, True), (middle[len(middle) // 2], False)):
        w = 2 * np.pi * cur.frequency_hz[k]
        X = cur.coefficients[k]
        y0 = X[0] + X[1 : H + 1].sum(axis=0)  # the orbit at tau = 0
        a = _orbit_amplitude(y0 * 1.002, w, 150)
        if stable:
            assert a == pytest.approx(cur.amplitude[k], rel=1e-4)
        else:  # it leaves the unstable orbit
            assert abs(a / cur.amplitude[k] - 1) > 0.05


def test_a_linear_oscillator_is_its_receptance():
    k, c, m = 40.0, 0.3, 2.0

    def lin(t, y, fe):
        return np.array([y[1], (fe - c * y[1] - k * y[0]) / m])

    cur = continue_frequency(PeriodicProblem(lin, 2, 0.7, 3), 0.2, 2.0, step=0.3)
    w = 2 * np.pi * cur.frequency_hz
    want = 0.7 / np.abs(k - m * w**2 + 1j * c * w)
    np.testing.assert_allclose(cur.amplitude, want, rtol=1e-9)
    assert cur.stable.all() and not cur.folds


def test_a_scalar_rhs_gives_the_broadcasting_rhs_curve():
    a = PeriodicProblem(duffing, 2, F, 3)
    b = PeriodicProblem(duffing_scalar, 2, F, 3)
    assert a.vectorised and not b.vectorised
    ca = continue_frequency(a, 0.1, 0.2, step=0.3, max_points=30)
    cb = continue_frequency(b, 0.1, 0.2, step=0.3, max_points=30)
    np.testing.assert_allclose(cb.frequency_hz, ca.frequency_hz, rtol=1e-9)
    np.testing.assert_allclose(cb.amplitude, ca.amplitude, rtol=1e-9)


def test_an_account_state_is_held_at_zero():
    def with_account(t, y, fe):  # y[2]: dissipated energy, grows without bound
        d = duffing(t, y[:2], fe)
        return np.array([d[0], d[1], C * y[1] ** 2])

    p = PeriodicProblem(with_account, 3, F, 3)
    assert list(p.active) == [0, 1]
    got = continue_frequency(p, 0.1, 0.2, step=0.3)
    want = continue_frequency(PeriodicProblem(duffing, 2, F, 3), 0.1, 0.2, step=0.3)
    np.testing.assert_allclose(got.amplitude, want.amplitude, rtol=1e-9)
    assert np.all(got.coefficients[:, :, 2] == 0.0)


def test_a_start_without_solution_is_an_error():
    def no_periodic(t, y, fe):  # x' >= 0.4: x drifts, no periodic solution
        return np.array([1.0 + 0.5 * np.sin(y[0]) + fe])

    with pytest.raises(RuntimeError, match="no periodic solution"):
        continue_frequency(PeriodicProblem(no_periodic, 1, 0.1, 2), 1.0, 2.0)

    def idle(t, y, fe):  # no state depends on any state
        return np.array([1.0 + 0.0 * y[0]])

    with pytest.raises(ValueError, match="no state"):
        continue_frequency(PeriodicProblem(idle, 1, 0.1, 2), 1.0, 2.0)
    with pytest.raises(ValueError, match="frequency_start"):
        continue_frequency(PeriodicProblem(duffing, 2, F, 1), 0.3, 0.2)


def _every_model():
    from cdpr_tmd.model.systems import systems

    slow = {"nonlinear_em", "translational_3dof"}  # their rhs_numpy loops over the samples
    for kind in sorted(systems()):
        if kind == "rigid_body":  # 18 states, a scalar rhs: its own test below
            continue
        marks = (pytest.mark.slow,) if kind in slow else ()
        yield pytest.param(kind, marks=marks, id=kind)


@pytest.mark.parametrize("kind", list(_every_model()))
def test_every_model_at_a_small_force_is_its_linear_frf(kind):
    """Through the model contract (``rhs_numpy``) alone: at 1e-4 N every model's HB
    amplitude is the linearised receptance's, without and with the TMD."""
    from cdpr_tmd.studies.frequency import linear_frf

    case = Case.paper().replace(model=kind)
    for c, name in ((case.without_tmd(), "no_tmd"), (case, "tmd")):
        s = c.system
        cur = continue_frequency(PeriodicProblem(s.rhs_numpy(c), s.n_states, 1e-4, 3),
                                 2.0, 3.5, step=0.3, state=s.states.index("z1"))  # fmt: skip
        assert cur.complete
        rec = linear_frf(case, cur.frequency_hz)[f"receptance_{name}"]
        np.testing.assert_allclose(cur.amplitude, 1e-4 * rec, rtol=1e-3)
        # translational_3dof's in-plane modes (27 Hz) lie above H omega: Hill's verdict of
        # "unstable" is re-checked by the monodromy there (docs/frequency.md)
        assert cur.stable.all()


def _two_modes(t, y, fe):
    """A slow damped mode (1 rad/s) driven by ``fe`` and a fast one (40 rad/s) coupled
    to it: linear, so its Floquet multipliers are ``exp(lambda T)`` of its matrix."""
    return np.array([y[1], fe - 0.05 * y[1] - y[0] + 0.3 * y[2],
                     y[3], -1600.0 * y[2] - 0.8 * y[3] + 0.3 * y[0]])  # fmt: skip


TWO_MODES = np.array([[0, 1, 0, 0], [-1, -0.05, 0.3, 0], [0, 0, 0, 1], [0.3, 0, -1600, -0.8]])


def test_monodromy_of_a_linear_system_is_exp_of_its_matrix():
    from scipy.linalg import expm

    prob = PeriodicProblem(_two_modes, 4, 0.1, 3)
    cur = continue_frequency(prob, 0.1, 0.3, step=0.3)
    assert prob.fastest_mode() == pytest.approx(40.0, rel=1e-3)  # above H omega here
    for j in (0, len(cur.frequency_hz) - 1):
        w = 2 * np.pi * cur.frequency_hz[j]
        mu = prob.monodromy_multipliers(cur.coefficients[j], w)
        want = np.linalg.eigvals(expm(TWO_MODES * 2 * np.pi / w))
        np.testing.assert_allclose(np.sort_complex(mu), np.sort_complex(want), atol=1e-7)
    assert cur.stable.all()


@pytest.mark.slow  # a five-harmonic curve and SciPy (2 s)
def test_monodromy_of_the_duffing_unstable_branch_is_scipys():
    # The middle branch of the Duffing response (H = 5): the multipliers of the
    # variational equation along the harmonic-balance orbit, against SciPy's DOP853 on
    # the same equation (x'' Jacobian -K - 3 ALPHA x^2), and Hill's verdict confirmed.
    prob = PeriodicProblem(duffing, 2, F, 5)
    cur = continue_frequency(prob, F0, F1, step=0.05)
    j = int(np.flatnonzero(~cur.stable)[len(np.flatnonzero(~cur.stable)) // 2])
    w = 2 * np.pi * cur.frequency_hz[j]
    X = cur.coefficients[j]
    mu = prob.monodromy_multipliers(X, w, steps=2048)
    H = 5

    def x_of(t):
        k = np.arange(1, H + 1)
        return X[0, 0] + X[1 : H + 1, 0] @ np.cos(k * w * t) + X[H + 1 :, 0] @ np.sin(k * w * t)

    def var(t, p):
        P = p.reshape(2, 2)
        J = np.array([[0.0, 1.0], [-K - 3 * ALPHA * x_of(t) ** 2, -C]])
        return (J @ P).ravel()

    r = solve_ivp(var, (0, 2 * np.pi / w), np.eye(2).ravel(), method="DOP853", rtol=1e-11,
                  atol=1e-13)  # fmt: skip
    want = np.linalg.eigvals(r.y[:, -1].reshape(2, 2))
    np.testing.assert_allclose(np.sort(np.abs(mu)), np.sort(np.abs(want)), rtol=1e-5)
    assert np.abs(mu).max() > 1.0  # unstable, as Hill says


@pytest.mark.slow  # 18 states, a scalar right-hand side: about 20 s
def test_the_rigid_body_with_its_tmd_is_continued_and_stable():
    # Its in-plane and tilt states are at rest on the orbit at the centre; with their
    # finite-difference step at round-off's scale the continuation stalled after the
    # first point (docs/frequency.md). Now: the whole range, its linearised receptance.
    from cdpr_tmd.studies.frequency import linear_frf

    case = Case.paper().replace(model="rigid_body")
    s = case.system
    cur = continue_frequency(PeriodicProblem(s.rhs_numpy(case), s.n_states, 1e-4, 1),
                             2.0, 3.5, step=0.3, state=s.states.index("z1"))  # fmt: skip
    assert cur.complete and cur.stable.all()
    rec = linear_frf(case, cur.frequency_hz)["receptance_tmd"]
    np.testing.assert_allclose(cur.amplitude, 1e-4 * rec, rtol=1e-5)


def test_a_state_at_rest_gets_a_finite_difference_step_above_round_off():
    # A fast mode (40 rad/s) not driven, so at rest on the orbit, whose force is a small
    # difference of large terms (as the cables' balanced in-plane tensions are): with a
    # step at round-off's scale its Jacobian was noise (Hill's matrix then invents
    # instabilities, docs/frequency.md); with the floor it is exact.
    def rest(t, y, fe):
        return np.array([y[1], fe - 0.05 * y[1] - y[0] + 0.3 * y[2],
                         y[3], (100.0 - 1600.0 * y[2] - 0.8 * y[3]) - 100.0])  # fmt: skip

    prob = PeriodicProblem(rest, 4, 1e-6, 2)
    cur = continue_frequency(prob, 0.1, 0.3, step=0.3)
    assert np.all(cur.coefficients[:, :, 2:] == 0.0) and cur.stable.all()
    assert np.all(prob.scale[2:] == prob.scale_floor[2:])  # at rest: the scale's floor
    X = cur.coefficients[-1][:, prob.active]
    _, RX, _ = prob.jacobian(X, 2 * np.pi * cur.frequency_hz[-1])
    # the zeroth harmonic's block is -mean(J): rows / columns (harmonic, state)
    np.testing.assert_allclose(-RX[2:4, 2:4], [[0.0, 1.0], [-1600.0, -0.8]], rtol=1e-6,
                               atol=1e-9)  # fmt: skip
