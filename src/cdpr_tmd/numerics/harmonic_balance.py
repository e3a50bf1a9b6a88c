"""Harmonic balance for any first-order model ``y' = f(t, y, fe)`` under a harmonic force
``fe = F cos(omega t)``: the periodic responses and their frequency response curves
(``docs/frequency.md``).

Model-independent: the only input is a right-hand side in the form of the model contract's
``rhs_numpy(case)`` (:class:`~cdpr_tmd.model.systems.spec.System`), ``f(t, y, fe) ->
dy/dt`` with ``y`` of shape (n,).  The method:

* each state is a truncated Fourier series in ``tau = omega t`` with ``H`` harmonics,
  ``y_i(tau) = a_0 + sum_k a_k cos(k tau) + b_k sin(k tau)``; the unknowns are the
  ``(2 H + 1) n`` coefficients;
* the residual ``R(X, omega) = omega D X - P f(E X)`` (``D``: d/dtau on the
  coefficients), with ``f`` evaluated at ``N`` equally spaced samples of one period
  (alternating frequency-time, AFT: ``E`` synthesises the samples, ``P`` is the discrete
  Fourier analysis, exact for ``N > 2 H``); the samples are evaluated at once when the
  right-hand side broadcasts over a trailing axis (``f(t, Y, fe)`` with ``Y`` of shape
  (n, N) returning (n, N), checked once against a loop), one by one otherwise;
* the Jacobian ``dR/dX = omega D - P J(t) E``, assembled from the time-domain Jacobians
  ``J(t_j) = df/dy`` (forward differences at every sample at once: ``n + 1`` evaluations of
  the ``N`` samples per Newton iteration; a state at rest on the orbit gets a step of at
  least :data:`FD_FLOOR`, not one at round-off's scale);
* pseudo-arclength continuation over ``omega`` in scaled unknowns (each state by its
  current amplitude, floored; ``omega`` by the range: the steps are relative), a
  tangent predictor and a Newton corrector with step-size control, so that the curve
  follows the folds of a hardening response;
* stability by Hill's method: the Floquet exponents are eigenvalues of ``-dR/dX``; of
  its ``(2 H + 1) n`` eigenvalues the ``n`` whose eigenvectors are centred on the zeroth
  harmonic are kept, and a point is stable when all have a negative real part; a point
  it marks unstable while a state is at rest on the orbit or a mode lies above
  ``H omega`` is re-checked on the monodromy of the variational equation (exponential
  midpoint rule);
* the folds: where the tangent's frequency component changes sign.

States the others do not depend on (energy accounts, a disabled TMD's states: their
column of ``df/dy`` is zero at random states) are not periodic unknowns: they are held
at 0.  The model's right-hand side must depend on time only through ``fe``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

#: Relative finite-difference step of the time-domain Jacobian.
FD_STEP = 1e-7
#: Newton's tolerance on the largest correction of the scaled unknowns.
NEWTON_TOL = 1e-10
#: Newton iterations of one corrector before the step is halved.
NEWTON_MAX = 12
#: Samples per period on which the amplitude (the largest |y| over a period) is read.
AMPLITUDE_SAMPLES = 512
#: Steps per period of the monodromy re-check (:meth:`PeriodicProblem.monodromy_multipliers`).
MONODROMY_STEPS = 256
#: Smallest finite-difference step (the states' SI units) of the Jacobian of a state at
#: rest on the orbit (:meth:`PeriodicProblem.jacobian`) and of the monodromy's.
FD_FLOOR = 1e-9


@dataclass(frozen=True)
class FourierBasis:
    """The AFT operators of ``harmonics`` harmonics on ``samples`` time samples.

    Attributes
    ----------
    harmonics : int
        H.
    samples : int
        N > 2 H.
    tau : ndarray, shape (N,)
        ``omega t`` at the samples, rad.
    synthesis : ndarray, shape (N, 2 H + 1)
        ``E``: the samples of ``[1, cos(k tau), sin(k tau)]`` (k = 1..H).
    analysis : ndarray, shape (2 H + 1, N)
        ``P``: coefficients from samples (``P E = I``).
    derivative : ndarray, shape (2 H + 1, 2 H + 1)
        ``D``: the coefficients of d/dtau.
    """

    harmonics: int
    samples: int
    tau: np.ndarray
    synthesis: np.ndarray
    analysis: np.ndarray
    derivative: np.ndarray


def fourier_basis(harmonics: int, samples: int | None = None) -> FourierBasis:
    """The AFT operators (:class:`FourierBasis`); ``samples`` defaults to the power of
    two at or above ``4 (H + 1)`` (at least 16: a cubic nonlinearity's harmonics up to
    ``3 H`` are not aliased onto the first ``H``)."""
    H = int(harmonics)
    if H < 1:
        raise ValueError(f"harmonics must be >= 1, got {harmonics!r}")
    N = int(samples) if samples is not None else max(16, 1 << int(np.ceil(np.log2(4 * (H + 1)))))
    if N <= 2 * H:
        raise ValueError(f"samples must exceed 2 harmonics = {2 * H}, got {N}")
    tau = 2.0 * np.pi * np.arange(N) / N
    return FourierBasis(H, N, tau, synthesis(H, tau), _analysis(H, tau), _derivative(H))


def synthesis(harmonics: int, tau: np.ndarray) -> np.ndarray:
    """``[1, cos(k tau), sin(k tau)]`` at ``tau`` (rad): shape (len(tau), 2 H + 1)."""
    kt = np.outer(np.asarray(tau, dtype=float), np.arange(1, harmonics + 1))
    return np.concatenate([np.ones((kt.shape[0], 1)), np.cos(kt), np.sin(kt)], axis=1)


def _analysis(H: int, tau: np.ndarray) -> np.ndarray:
    P = synthesis(H, tau).T * (2.0 / tau.size)
    P[0] *= 0.5
    return P


def _derivative(H: int) -> np.ndarray:
    D = np.zeros((2 * H + 1, 2 * H + 1))
    for k in range(1, H + 1):
        D[k, H + k] = k  # d/dtau (b sin k tau) = k b cos k tau
        D[H + k, k] = -k  # d/dtau (a cos k tau) = -k a sin k tau
    return D


class PeriodicProblem:
    """The harmonic-balance equations of ``y' = f(t, y, fe)`` under ``fe = level cos(omega
    t)``.

    Parameters
    ----------
    rhs : callable
        ``rhs(t, y, fe) -> dy/dt``, ``y`` of shape (n,) (SI units of the model's states).
    n_states : int
        n.
    level : float
        Force amplitude F, N.
    harmonics : int
        H.
    samples : int, optional
        Time samples N (:func:`fourier_basis`).
    """

    def __init__(self, rhs: Callable, n_states: int, level: float, harmonics: int,
                 samples: int | None = None) -> None:  # fmt: skip
        self.rhs = rhs
        self.n = int(n_states)
        self.level = float(level)
        self.basis = fourier_basis(harmonics, samples)
        b = self.basis
        self.fe = self.level * np.cos(b.tau)
        self.vectorised = self._probe_vectorised()
        self.active = self._active_states()
        self.na = int(self.active.size)
        self.scale = np.ones(self.na)
        #: The scales' floors (``continue_frequency`` sets them): a state whose scale is
        #: at its floor is at rest on the orbit, and its finite-difference step is at
        #: least :data:`FD_FLOOR` (None: no floor).
        self.scale_floor: np.ndarray | None = None
        self.evaluations = 0  # time samples evaluated
        C, N = 2 * b.harmonics + 1, b.samples
        # dF[c, d] = sum_j P[c, j] J_j E[j, d]: one matrix product with J's samples
        self._PE = (b.analysis[:, :, None] * b.synthesis[None, :, :]).transpose(0, 2, 1)
        self._PE = np.ascontiguousarray(self._PE.reshape(C * C, N))
        self._Dk = np.kron(b.derivative, np.eye(self.na))
        tau = 2.0 * np.pi * np.arange(AMPLITUDE_SAMPLES) / AMPLITUDE_SAMPLES
        self._E_fine = synthesis(b.harmonics, tau)

    def set_level(self, level: float) -> None:
        """Set the force amplitude F (N)."""
        self.level = float(level)
        self.fe = self.level * np.cos(self.basis.tau)

    # -- the right-hand side at the samples --------------------------------------------
    def _loop(self, t: np.ndarray, Y: np.ndarray, fe: np.ndarray) -> np.ndarray:
        return np.array([np.asarray(self.rhs(t[j], Y[j], fe[j]), dtype=float)
                         for j in range(Y.shape[0])])  # fmt: skip

    def _probe_vectorised(self) -> bool:
        rng = np.random.default_rng(12345)
        Y = rng.normal(scale=1e-3, size=(5, self.n))
        t = np.linspace(0.1, 0.5, 5)
        fe = np.linspace(-1.0, 1.0, 5)
        want = self._loop(t, Y, fe)
        try:
            with np.errstate(all="ignore"):
                got = np.asarray(self.rhs(t, Y.T, fe), dtype=float)
        except Exception:  # noqa: BLE001  (any failure: the right-hand side is scalar)
            return False
        return got.shape == (self.n, 5) and np.allclose(got.T, want, rtol=1e-12, atol=1e-300)

    def samples_rhs(self, t: np.ndarray, Y: np.ndarray, fe: np.ndarray) -> np.ndarray:
        """``f`` at every row of ``Y`` (shape (m, n)): shape (m, n)."""
        self.evaluations += Y.shape[0]
        if self.vectorised:
            return np.asarray(self.rhs(t, Y.T, fe), dtype=float).T
        return self._loop(t, Y, fe)

    def _active_states(self) -> np.ndarray:
        """The states some derivative depends on (a zero column of df/dy at random
        states: an account or an idle state, held at 0)."""
        rng = np.random.default_rng(2024)
        Y = rng.normal(scale=1e-3, size=(3, self.n))
        t = np.zeros(3)
        fe = np.array([0.3, -0.7, 1.1])
        f0 = self._loop(t, Y, fe)
        used = np.zeros(self.n, dtype=bool)
        for i in range(self.n):
            Yp = Y.copy()
            Yp[:, i] += 1e-6
            used[i] = np.any(self._loop(t, Yp, fe) != f0)
        return np.flatnonzero(used)

    # -- residual and Jacobian ---------------------------------------------------------
    def _full(self, Xa: np.ndarray) -> np.ndarray:
        Y = np.zeros((self.basis.samples, self.n))
        Y[:, self.active] = self.basis.synthesis @ Xa
        return Y

    def residual(self, Xa: np.ndarray, omega: float) -> np.ndarray:
        """``R`` (shape (2 H + 1, n_active)) at coefficients ``Xa`` (same shape) and
        ``omega`` (rad/s)."""
        b = self.basis
        F = self.samples_rhs(b.tau / omega, self._full(Xa), self.fe)[:, self.active]
        return omega * (b.derivative @ Xa) - b.analysis @ F

    def jacobian(self, Xa: np.ndarray, omega: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(R, dR/dX, dR/domega)``: the residual flattened (m = (2 H + 1) n_active,
        coefficient-major), its Jacobian (m, m) and its frequency derivative (m,)."""
        b = self.basis
        N, na = b.samples, self.na
        t = b.tau / omega
        Y = self._full(Xa)
        h = FD_STEP * np.maximum(np.abs(Y[:, self.active]).max(axis=0), self.scale)
        if self.scale_floor is not None:  # a state at rest: no step at round-off's scale
            h = np.where(self.scale <= self.scale_floor, np.maximum(h, FD_FLOOR), h)
        # every perturbed state in one evaluation of (na + 1) N samples
        Ys = np.repeat(Y[None], na + 1, axis=0)
        for q, i in enumerate(self.active):
            Ys[q + 1, :, i] += h[q]
        Fs = self.samples_rhs(np.tile(t, na + 1), Ys.reshape(-1, self.n),
                              np.tile(self.fe, na + 1)).reshape(na + 1, N, self.n)  # fmt: skip
        Fs = Fs[:, :, self.active]
        F0 = Fs[0]
        Jt = ((Fs[1:] - F0) / h[:, None, None]).transpose(1, 2, 0)  # (N, a, b): df_a/dy_b
        R = omega * (b.derivative @ Xa) - b.analysis @ F0
        C = 2 * b.harmonics + 1
        dF = (self._PE @ Jt.reshape(N, na * na)).reshape(C, C, na, na)  # [c, d, a, b]
        m = C * na
        RX = self._Dk * omega - dF.transpose(0, 2, 1, 3).reshape(m, m)
        # the time t = tau / omega enters only through fe(tau): dR/domega = D X
        Rw = (b.derivative @ Xa).ravel()
        return R.ravel(), RX, Rw

    # -- what a solution tells ---------------------------------------------------------
    def amplitude(self, Xa: np.ndarray, state: int = 0) -> float:
        """The largest ``|y_state|`` over a period (state's unit): the largest of
        :data:`AMPLITUDE_SAMPLES` samples, refined by a parabola (0 for a state held at
        0)."""
        q = np.flatnonzero(self.active == state)
        if q.size == 0:
            return 0.0
        y = np.abs(self._E_fine @ Xa[:, q[0]])
        j = int(np.argmax(y))
        ym, y0, yp = y[j - 1], y[j], y[(j + 1) % y.size]
        curv = ym - 2.0 * y0 + yp  # the parabola through the largest sample and its two
        if curv < 0.0:  # neighbours: its vertex (error O(h^4) instead of O(h^2))
            return float(y0 - (ym - yp) ** 2 / (8.0 * curv))
        return float(y0)

    def floquet_exponents(self, RX: np.ndarray) -> np.ndarray:
        """The ``n_active`` Floquet exponents (1/s) by Hill's method: of the eigenvalues
        of ``-dR/dX``, those whose eigenvectors are centred on the zeroth harmonic (the
        smallest ``|sum k |c_k|^2| / sum |c_k|^2`` over the complex harmonics ``c_k``, k =
        -H..H, each state scaled by its amplitude; Lazarus and Thomas 2010): each
        physical exponent's own member of its family ``lambda + i k omega``, not the
        shifted or spurious ones the truncation puts towards the highest harmonics."""
        lam, V = np.linalg.eig(-RX)
        H = self.basis.harmonics
        Vs = V.reshape(2 * H + 1, self.na, -1) / self.scale[None, :, None]
        a, b = Vs[1 : H + 1], Vs[H + 1 :]
        w_pos = (np.abs(a - 1j * b) ** 2).sum(axis=1)  # |c_k|^2, k = 1..H
        w_neg = (np.abs(a + 1j * b) ** 2).sum(axis=1)  # |c_-k|^2
        k = np.arange(1, H + 1)[:, None]
        total = (np.abs(Vs[0]) ** 2).sum(axis=0) * 4.0 + w_pos.sum(axis=0) + w_neg.sum(axis=0)
        centroid = np.abs((k * (w_pos - w_neg)).sum(axis=0)) / total
        order = np.lexsort((np.abs(lam.imag), np.round(centroid, 6)))
        return lam[order[: self.na]]

    def _linearisation(self) -> tuple[np.ndarray, np.ndarray]:
        """``df/dy`` (n, n) and ``df/dfe`` (n,) about y = 0, fe = 0 (forward differences)."""
        y0 = np.zeros((1, self.n))
        f0 = self._loop(np.zeros(1), y0, np.zeros(1))[0]
        J = np.zeros((self.n, self.n))
        for i in range(self.n):
            yp = y0.copy()
            yp[0, i] = 1e-7
            J[:, i] = (self._loop(np.zeros(1), yp, np.zeros(1))[0] - f0) / 1e-7
        return J, self._loop(np.zeros(1), y0, np.ones(1))[0] - f0

    def fastest_mode(self) -> float:
        """The largest imaginary part of the linearisation's eigenvalues about y = 0
        (rad/s): the fastest mode's frequency, cached.  Where it exceeds ``H omega``
        Hill's truncated method is not to be trusted (:func:`continue_frequency` then
        re-checks the points it marks unstable)."""
        if not hasattr(self, "_fastest"):
            J, _ = self._linearisation()
            a = self.active
            self._fastest = float(np.max(np.abs(np.linalg.eigvals(J[np.ix_(a, a)]).imag)))
        return self._fastest

    def monodromy_multipliers(self, Xa: np.ndarray, omega: float,
                              steps: int = MONODROMY_STEPS) -> np.ndarray:  # fmt: skip
        """The Floquet multipliers of the periodic solution ``Xa`` at ``omega`` (rad/s):
        the eigenvalues of the monodromy matrix of the variational equation ``Phi' =
        J(t) Phi`` over one period, ``J`` the time-domain Jacobian along the orbit
        (central differences, :meth:`_time_jacobians`), integrated by the second-order
        Magnus (exponential midpoint) rule on ``steps`` equal steps: exact for a constant
        ``J``, unconditionally stable, so a fast, stiff mode needs no small step (only the
        orbit's own variation sets it).  Shape (n_active,), complex."""
        h = 2.0 * np.pi / omega / steps
        tau = 2.0 * np.pi * (np.arange(steps) + 0.5) / steps  # the midpoints
        steps_exp = _expm(h * self._time_jacobians(Xa, omega, tau))  # all steps at once
        phi = np.eye(self.na)
        for e in steps_exp:
            phi = e @ phi
        return np.linalg.eigvals(phi)

    def _time_jacobians(self, Xa: np.ndarray, omega: float, tau: np.ndarray) -> np.ndarray:
        """``df/dy`` of the active states along the orbit ``Xa`` at ``tau`` (rad):
        shape (len(tau), n_active, n_active)."""
        b = self.basis
        m, na = tau.size, self.na
        Y = np.zeros((m, self.n))
        Y[:, self.active] = synthesis(b.harmonics, tau) @ Xa
        fe = self.level * np.cos(tau)
        # central differences, each state's step relative to its largest value on the
        # orbit with an absolute floor (SI units): a state at rest on the orbit (an
        # in-plane one at a symmetric pose) must not get a step at round-off's scale
        h = np.maximum(FD_STEP * np.abs(Y[:, self.active]).max(axis=0), FD_FLOOR)
        Ys = np.repeat(Y[None], 2 * na, axis=0)
        for q, i in enumerate(self.active):
            Ys[q, :, i] += h[q]
            Ys[na + q, :, i] -= h[q]
        Fs = self.samples_rhs(np.tile(tau / omega, 2 * na), Ys.reshape(-1, self.n),
                              np.tile(fe, 2 * na)).reshape(2 * na, m, self.n)  # fmt: skip
        Fs = Fs[:, :, self.active]
        return ((Fs[:na] - Fs[na:]) / (2.0 * h[:, None, None])).transpose(1, 2, 0)

    def linear_guess(self, omega: np.ndarray) -> np.ndarray:
        """The linearised response about y = 0 (first harmonic only): complex amplitudes
        of every active state per frequency, shape (len(omega), n_active) (state units
        per the force's cosine)."""
        J, B = self._linearisation()
        B = B * self.level
        a = self.active
        Ja, Ba = J[np.ix_(a, a)], B[a]
        eye = np.eye(self.na)
        return np.array([np.linalg.solve(1j * w * eye - Ja, Ba) for w in np.asarray(omega)])


@dataclass
class FrequencyCurve:
    """One continued frequency response curve (SI units).

    Attributes
    ----------
    frequency_hz : ndarray, shape (p,)
        Forcing frequency of each point, Hz.
    amplitude : ndarray, shape (p,)
        The largest |y_state| over a period (m for z1).
    stable : ndarray of bool, shape (p,)
        Hill's method's verdict.
    coefficients : ndarray, shape (p, 2 H + 1, n)
        The Fourier coefficients of every state (0 for a state held at 0).
    floquet : ndarray, shape (p, n_active), complex
        The Floquet exponents (1/s).
    folds : list of dict
        ``{"frequency_hz", "amplitude"}`` of each fold (turning point in frequency).
    complete : bool
        The curve reached ``frequency_end`` (False: the point budget or the step
        control stopped it; ``reason`` says which).
    reason : str
    evaluations : int
        Samples of the right-hand side evaluated.
    """

    frequency_hz: np.ndarray
    amplitude: np.ndarray
    stable: np.ndarray
    coefficients: np.ndarray
    floquet: np.ndarray
    folds: list = field(default_factory=list)
    complete: bool = True
    reason: str = ""
    evaluations: int = 0


def _newton(prob: PeriodicProblem, Xa: np.ndarray, omega: float, S: np.ndarray, wref: float,
            tangent: np.ndarray | None, u_pred: np.ndarray | None, fixed_omega: bool):  # fmt: skip
    """Newton on ``R = 0`` plus the arclength equation (or ``omega`` fixed), in scaled
    unknowns ``u = [X / S, omega / wref]``.  Returns ``(Xa, omega, RX, Rw, iterations)``
    or None."""
    shape = Xa.shape
    Srep = np.tile(S, shape[0])
    for it in range(1, NEWTON_MAX + 1):
        try:
            R, RX, Rw = prob.jacobian(Xa, omega)
        except (ArithmeticError, ValueError):  # the model refuses the state: a smaller step
            return None
        G = np.hstack([RX * Srep[None, :], (Rw * wref)[:, None]])  # dR/du
        if fixed_omega:
            row, rhs_last = np.zeros(G.shape[1]), 0.0
            row[-1] = 1.0
        else:
            u = np.concatenate([Xa.ravel() / Srep, [omega / wref]])
            row, rhs_last = tangent, float(tangent @ (u - u_pred))
        du = _solve(np.vstack([G, row[None, :]]), -np.concatenate([R, [rhs_last]]))
        if not np.all(np.isfinite(du)):
            return None
        Xa = Xa + (du[:-1] * Srep).reshape(shape)
        omega = omega + du[-1] * wref
        if omega <= 0:
            return None
        if np.max(np.abs(du)) < NEWTON_TOL:
            # the Jacobian of the last iterate (a correction below NEWTON_TOL away) serves
            # the tangent and the stability
            return Xa, omega, RX, Rw, it
    return None


def _start(prob: PeriodicProblem, X: np.ndarray, w0: float, wref: float, scales: Callable):
    """The periodic solution at ``w0``: Newton from the linearised response, or, if that
    fails, the force raised from a tenth of ``prob.level`` in steps of 1.25 (each
    solution the next one's guess)."""
    level = prob.level
    sol = _newton(prob, X, w0, scales(X), wref, None, None, fixed_omega=True)
    ramp = level * np.geomspace(0.1, 1.0, 12)
    j = 0
    try:
        while sol is None and j < ramp.size:
            prob.set_level(ramp[j])
            X_try = X * (ramp[j] / level) if j == 0 else X
            got = _newton(prob, X_try, w0, scales(X_try), wref, None, None, fixed_omega=True)
            if got is None:
                return None
            X = got[0]
            j += 1
            if j == ramp.size:
                sol = got
    finally:
        prob.set_level(level)
    return sol


def _expm(A: np.ndarray) -> np.ndarray:
    """The matrix exponential of each matrix of ``A`` (shape (k, n, n)): the Taylor series
    to degree 16 of ``A / 2^s``, ``s`` the smallest making every 1-norm at most 1/2 (its
    remainder below 1e-19), then ``s`` squarings; NumPy products only (a LAPACK call per
    tiny matrix, as SciPy's ``expm`` makes, is slow under a threaded BLAS)."""
    norm = float(np.abs(A).sum(axis=1).max()) if A.size else 0.0
    sq = max(0, int(np.ceil(np.log2(norm / 0.5)))) if norm > 0.5 else 0
    X = A / 2.0**sq
    E = np.eye(A.shape[-1]) + X
    term = X
    for k in range(2, 17):
        term = term @ X / k
        E = E + term
    for _ in range(sq):
        E = E @ E
    return E


def _solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``A x = b``; the least-squares solution of least norm when ``A`` is singular (a
    neutral direction: e.g. an undamped free motion that any offset of solves)."""
    try:
        return np.linalg.solve(A, b)
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(A, b, rcond=1e-13)[0]


def _tangent(RX: np.ndarray, Rw: np.ndarray, S: np.ndarray, wref: float, prev: np.ndarray):
    Srep = np.tile(S, RX.shape[0] // S.size)
    G = np.hstack([RX * Srep[None, :], (Rw * wref)[:, None]])
    A = np.vstack([G, prev[None, :]])
    e = np.zeros(A.shape[0])
    e[-1] = 1.0
    t = _solve(A, e)
    return t / np.linalg.norm(t)


def continue_frequency(prob: PeriodicProblem, frequency_start: float, frequency_end: float,
                       *, step: float = 0.02, max_points: int = 500, state: int = 0,
                       stability_tol: float = 1e-6, stability: bool = True) -> FrequencyCurve:  # fmt: skip
    """The frequency response of ``prob`` from ``frequency_start`` to ``frequency_end``
    (Hz, increasing) by pseudo-arclength continuation.

    Parameters
    ----------
    prob : PeriodicProblem
    frequency_start, frequency_end : float
        Hz, ``0 < start < end``.
    step : float
        Largest arclength step in scaled unknowns (the frequency range and each state's
        current amplitude are 1); the first step is a fifth of it.
    max_points : int
        Point budget (the curve stops there, ``complete = False``).
    state : int
        The state whose amplitude is read (0: z1).
    stability_tol : float
        A point is unstable when a Floquet exponent's real part exceeds
        ``stability_tol * omega`` (1/s; the margin absorbs the round-off of undamped
        modes).
    stability : bool
        Hill's method at every point; where it says unstable while a state is at rest
        on the orbit or the linearisation has a mode above ``H omega``, the monodromy
        (:meth:`PeriodicProblem.monodromy_multipliers`) decides (``floquet`` keeps Hill's
        exponents).  False: none (about a third less work per point;
        ``stable`` is then False and ``floquet`` empty at every point, for a caller that
        needs only the amplitudes, such as a peak).

    Returns
    -------
    FrequencyCurve
    """
    if not (0.0 < frequency_start < frequency_end):
        raise ValueError("continue_frequency needs 0 < frequency_start < frequency_end (Hz)")
    if prob.na == 0:
        raise ValueError("harmonic balance: no state depends on the states (nothing oscillates)")
    w0, w1 = 2 * np.pi * frequency_start, 2 * np.pi * frequency_end
    wref = w1 - w0
    # floors of the scales: a millionth of each state's largest linearised amplitude, and
    # at least a millionth of the largest of all (a state the linearisation leaves at
    # rest, e.g. an in-plane one at a symmetric pose, must not magnify round-off)
    floor = 1e-6 * np.abs(prob.linear_guess(np.linspace(w0, w1, 400))).max(axis=0)
    floor = np.maximum(floor, max(floor.max(), 1e-300))
    prob.scale_floor = floor
    H, na = prob.basis.harmonics, prob.na

    def scales(X):  # each state by its own amplitude: steps are relative
        return np.maximum(np.sqrt((X**2).sum(axis=0)), floor)

    X = np.zeros((2 * H + 1, na))
    g = prob.linear_guess(np.array([w0]))[0]
    X[1], X[H + 1] = g.real, -g.imag  # Re(g e^{i tau}) = Re g cos - Im g sin
    sol = _start(prob, X, w0, wref, scales)
    if sol is None:
        raise RuntimeError(f"harmonic balance: no periodic solution found at {frequency_start} Hz")
    X, w, RX, Rw, _ = sol
    S = scales(X)
    pts = []

    def record(X, w, RX):
        lam = prob.floquet_exponents(RX) if stability else np.zeros(0, dtype=complex)
        full = np.zeros((2 * H + 1, prob.n))
        full[:, prob.active] = X
        stable = stability and bool(np.all(lam.real <= stability_tol * w))
        at_rest = bool(np.any(np.sqrt((X**2).sum(axis=0)) <= floor))
        if stability and not stable and (at_rest or prob.fastest_mode() > H * w):
            # a state at rest on the orbit (its finite-difference step in Hill's matrix at
            # round-off's scale) or a mode above H omega (beyond the truncation): Hill's
            # verdict of "unstable" is suspect, the monodromy of the variational equation
            # decides (docs/frequency.md)
            mu = prob.monodromy_multipliers(X, w)
            stable = bool(np.all(np.abs(mu) <= np.exp(stability_tol * 2.0 * np.pi)))
        pts.append((w / (2 * np.pi), prob.amplitude(X, state), stable, full, lam))

    record(X, w, RX)
    prev = np.zeros(X.size + 1)
    prev[-1] = 1.0
    t = _tangent(RX, Rw, S, wref, prev)
    tangents = [t[-1]]
    ds_max = float(step)
    ds, ds_min = ds_max / 5, ds_max * 1e-4
    complete, reason = False, "the point budget (frequency.max_points) ran out"
    while len(pts) < max_points:
        Srep = np.tile(S, 2 * H + 1)
        prob.scale = S
        u = np.concatenate([X.ravel() / Srep, [w / wref]])
        u_pred = u + ds * t
        Xp = (u_pred[:-1] * Srep).reshape(X.shape)
        wp = u_pred[-1] * wref
        last = wp >= w1
        sol = _newton(prob, Xp, w1 if last else wp, S, wref, t, u_pred, fixed_omega=last)
        t_new = None
        if sol is not None:
            t_new = _tangent(sol[2], sol[3], S, wref, t)
            if t_new @ t < 0.8 and ds > ds_min:  # too sharp a turn: a smaller step
                sol = None
        if sol is None:
            ds *= 0.5
            if ds < ds_min:
                reason = "the step control failed (step below 1e-4 frequency.step)"
                break
            continue
        X, w, RX, Rw, iters = sol
        # the tangent in the new point's scales
        S_new = scales(X)
        t = t_new * np.concatenate([np.tile(S / S_new, 2 * H + 1), [1.0]])
        t /= np.linalg.norm(t)
        S = S_new
        record(X, w, RX)
        tangents.append(t[-1])
        if last:
            complete, reason = True, ""
            break
        if w < w0:
            reason = "the curve turned back below frequency_start"
            break
        ds = min(ds_max, ds * 1.5) if iters <= 3 else (ds * 0.7 if iters >= 6 else ds)
    f = np.array([p[0] for p in pts])
    amp = np.array([p[1] for p in pts])
    folds = []
    tw = np.asarray(tangents)
    for j in np.flatnonzero(np.sign(tw[1:]) != np.sign(tw[:-1])):
        s = tw[j] / (tw[j] - tw[j + 1])  # where d omega / ds = 0, linearly
        folds.append({"frequency_hz": float(f[j] + s * (f[j + 1] - f[j])),
                      "amplitude": float(amp[j] + s * (amp[j + 1] - amp[j]))})  # fmt: skip
    return FrequencyCurve(
        frequency_hz=f,
        amplitude=amp,
        stable=np.array([p[2] for p in pts], dtype=bool),
        coefficients=np.array([p[3] for p in pts]),
        floquet=np.array([p[4] for p in pts]),
        folds=folds,
        complete=complete,
        reason=reason,
        evaluations=prob.evaluations,
    )


__all__ = [
    "FourierBasis",
    "FrequencyCurve",
    "PeriodicProblem",
    "continue_frequency",
    "fourier_basis",
    "synthesis",
]
