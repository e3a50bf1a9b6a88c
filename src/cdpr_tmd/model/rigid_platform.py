"""The rigid platform's statics and linearisation (``docs/rigid_body.md``): the cables'
potential over the platform's six coordinates, its stiffness matrix at the static
equilibrium, the condensed heave stiffness and the band bound of the ``rigid_body``
model (:mod:`cdpr_tmd.model.systems.rigid_body`), and the linearised out-of-plane modes
(heave, roll, pitch).

Coordinates ``q = (x, y, z, rx, ry, rz)``: the platform centre's displacement from the
equilibrium at the pose (m) and the rotation vector (rad).  Kept apart from the model's
kernel module, whose source is hashed into its generated kernel.
"""

from __future__ import annotations

import math

import numpy as np

from cdpr_tmd.errors import ConfigError
from cdpr_tmd.model.tensions import equilibrium_tensions, pose_directions

#: ``band_offset`` of a case for which no band bound is claimed (no early stop).
NO_BOUND = 1e300
#: The band bound's share of the condensed heave stiffness's quadratic energy (the
#: condensed potential measured 1 + c b^2 times it, c = 110-170 m^-2, on the built-in
#: robot: ``docs/rigid_body.md``).
BAND_SAFETY = 0.99
#: Heave displacements (m) at which :func:`band_bound_holds` compares the bound with the
#: numerical minimum of the potential.
BAND_CHECKS = (1e-2, 1e-1)

#: Relative tolerance of the in-plane moment balance the rigid-body model needs at the
#: pose (the moment about z of the equilibrium tensions, relative to the largest
#: tension times the platform's size).
MOMENT_TOL = 1e-9

#: The coordinates other than the heave (x, y, rx, ry, rz).
_REST = [0, 1, 3, 4, 5]


def check_rigid_case(case) -> None:
    """The rigid-body model's conditions on a case: the in-plane equilibrium at the
    pose (a ConfigError naming ``tension.minimum``), whose tensions (a force balance)
    must balance the moment about z too (else a ConfigError naming
    ``robot.platform_anchors``; robots whose platform is a scaled copy of the frame,
    the built-in one, do at every pose)."""
    dist = equilibrium_tensions(case)
    b = np.array(case.robot.platform_anchors)
    u = dist.directions
    moment = float(np.sum(dist.tensions * (b[:, 0] * u[:, 1] - b[:, 1] * u[:, 0])))
    scale = float(np.max(np.abs(dist.tensions))) * max(max(case.robot.platform_size()), 1e-9)
    if abs(moment) > MOMENT_TOL * scale:
        raise ConfigError(
            "robot.platform_anchors",
            f"at (x={case.x:g} m, y={case.y:g} m) the equilibrium tensions (a force "
            f"balance, docs/platform_3dof.md) leave a moment of {moment:.3g} N m about z "
            f'on the platform: model.kind = "{case.model}" needs a pose where they '
            "balance it (docs/rigid_body.md)",
        )


def pose_data(case):
    """``(b (n, 2), d0 (n, 2), l0, k, b_law, T)`` at the case's pose (m, N/m, N s/m, N)."""
    d0, l0 = pose_directions(case.robot, case.x, case.y)
    T = equilibrium_tensions(case).tensions
    k = np.asarray(case.stiffness(l0), dtype=float)
    bl = np.asarray(case.damping(l0), dtype=float)
    return np.array(case.robot.platform_anchors, dtype=float), d0, l0, k, bl, T


def cable_potential_numpy(case):
    """``V(q) -> float`` (J): the cables' potential at generalised coordinates
    ``q = (x, y, z, rx, ry, rz)`` (m and the rotation vector, rad), independent of the
    kernel (the rotation from Rodrigues' formula; plain floats, for speed)."""
    bp, d0, l0, k, _, T = pose_data(case)
    cols = (bp[:, 0], bp[:, 1], d0[:, 0], d0[:, 1], l0, k, T)
    cables = [tuple(map(float, v)) for v in zip(*cols, strict=True)]

    def V(q):
        x, y, z, rx, ry, rz = (float(v) for v in q)
        th2 = rx * rx + ry * ry + rz * rz
        if th2 < 1e-16:  # series: sin(t)/t, (1 - cos t)/t^2 to the t^2 term
            a, c = 1.0 - th2 / 6.0, 0.5 - th2 / 24.0
        else:
            th = math.sqrt(th2)
            a, c = math.sin(th) / th, (1.0 - math.cos(th)) / th2
        out = 0.0
        for bx, by, dx0, dy0, l, kk, t in cables:
            # (R - I) b = a (r x b) + c r x (r x b), b = (bx, by, 0)
            cx, cy, cz = -rz * by, rz * bx, rx * by - ry * bx
            ex, ey, ez = ry * cz - rz * cy, rz * cx - rx * cz, rx * cy - ry * cx
            ux, uy, uz = x + a * cx + c * ex, y + a * cy + c * ey, z + a * cz + c * ez
            dx, dy = dx0 - ux, dy0 - uy
            L = math.sqrt(dx * dx + dy * dy + uz * uz)
            s = (ux * ux + uy * uy + uz * uz - 2.0 * (dx0 * ux + dy0 * uy)) / (L + l)
            out += 0.5 * kk * s * s + t * s
        return out

    return V


def stiffness_matrix(case, h: float = 1e-5) -> np.ndarray:
    """The cables' stiffness at the equilibrium, (6, 6): the Hessian of the potential
    over ``(x, y, z, rx, ry, rz)`` (N/m, N/rad, N m/rad), by central differences of
    step ``h`` (m, rad; truncation error about ``h^2`` relative).  At a rest point the
    Hessian does not depend on how the rotation is parametrised."""
    V = cable_potential_numpy(case)
    n = 6
    H = np.empty((n, n))
    e = np.eye(n) * h
    v0 = V(np.zeros(n))
    for i in range(n):
        H[i, i] = (V(e[i]) - 2.0 * v0 + V(-e[i])) / (h * h)
        for j in range(i):
            H[i, j] = H[j, i] = (
                V(e[i] + e[j]) - V(e[i] - e[j]) - V(-e[i] + e[j]) + V(-e[i] - e[j])
            ) / (4.0 * h * h)
    return 0.5 * (H + H.T)


def condensed_heave_stiffness(H: np.ndarray) -> float:
    """The heave stiffness (N/m) left when the other five coordinates relax: the Schur
    complement of ``H[2, 2]`` (0 if the rest is not positive definite)."""
    Hr = H[np.ix_(_REST, _REST)]
    if np.min(np.linalg.eigvalsh(Hr)) <= 0.0:
        return 0.0
    c = H[2, _REST]
    return float(H[2, 2] - c @ np.linalg.solve(Hr, c))


def condensed_minimum(V, H: np.ndarray, b: float) -> float:
    """The numerical minimum (J) of the potential ``V`` over the five coordinates other
    than the heave, at heave ``b`` (m), from the linear prediction (BFGS)."""
    from scipy.optimize import minimize

    Hr = H[np.ix_(_REST, _REST)]
    x0 = -np.linalg.solve(Hr, H[_REST, 2] * b)

    def f(x):
        q = np.zeros(6)
        q[_REST] = x
        q[2] = b
        return V(q)

    gtol = 1e-7 * float(H[2, 2]) * b  # N or N m: 1e-7 of the heave force at b
    res = minimize(f, x0, method="BFGS", options={"gtol": gtol, "maxiter": 200})
    return float(min(res.fun, f(x0)))


def band_bound_holds(case, H: np.ndarray, k_heave: float) -> bool:
    """Whether the band bound ``BAND_SAFETY k_heave b^2 / 2`` lies below the minimum of
    the cables' potential at each heave ``b`` of :data:`BAND_CHECKS` (a numerical check,
    not a proof; ``docs/rigid_body.md``)."""
    if not k_heave > 0.0:
        return False
    V = cable_potential_numpy(case)
    return all(
        condensed_minimum(V, H, b) >= BAND_SAFETY * 0.5 * k_heave * b * b for b in BAND_CHECKS
    )


_ROW_CACHE: dict = {}


def cable_row(case) -> tuple[np.ndarray, float, float]:
    """``(table row, k_band, band_offset)`` of the ``rigid_body`` model
    (:mod:`cdpr_tmd.model.systems.rigid_body`: ``[bx, by, dx0, dy0, l0, k, b, T]``
    field-major; the band bound's factor, J/m^2, and offset, J), once per robot, pose,
    laws, pretension and minimum tension."""
    key = (case.robot, case.x, case.y, case.stiffness, case.damping, case.pretension,
           case.tension_min)  # fmt: skip
    hit = _ROW_CACHE.get(key)
    if hit is None:
        bp, d0, l0, k, bl, T = pose_data(case)
        row = np.concatenate([bp[:, 0], bp[:, 1], d0[:, 0], d0[:, 1], l0, k, bl, T])
        row.setflags(write=False)
        H = stiffness_matrix(case)
        k_heave = condensed_heave_stiffness(H)
        if band_bound_holds(case, H, k_heave):
            hit = (row, 0.5 * BAND_SAFETY * k_heave, 0.0)
        else:
            hit = (row, 0.0, NO_BOUND)
        if len(_ROW_CACHE) >= 4096:
            _ROW_CACHE.clear()
        _ROW_CACHE[key] = hit
    return hit


#: The out-of-plane coordinates of :func:`stiffness_matrix`: heave z, roll rx, pitch ry.
OUT_OF_PLANE = [2, 3, 4]


def out_of_plane_modes(case) -> list[dict]:
    """The linearised out-of-plane modes of the platform alone (no TMD, no damping) at
    the equilibrium tensions, sorted by frequency.

    Heave, roll and pitch decouple from the in-plane coordinates at first order (the
    cables lie in the plane), so the modes solve ``K v = w^2 M v`` on the (3, 3)
    out-of-plane block of :func:`stiffness_matrix` with ``M = diag(m_e, I_x, I_y)``.

    Returns
    -------
    list of dict
        ``frequency_rad_s`` (rad/s) and the mode shape ``heave`` (m), ``roll``,
        ``pitch`` (rad, rotations about the platform's x and y axes), scaled to
        ``v^T M v = m_e`` (a pure heave mode has heave 1) with its largest
        mass-weighted part positive.
    """
    from scipy.linalg import eigh

    K = stiffness_matrix(case)[np.ix_(OUT_OF_PLANE, OUT_OF_PLANE)]
    ix, iy, _ = case.platform_inertia
    m = float(case.platform_mass)
    M = np.diag([m, ix, iy])
    w2, vec = eigh(K, M)  # v^T M v = 1
    out = []
    for j in np.argsort(w2):
        v = vec[:, j] * math.sqrt(m)
        weighted = v * np.sqrt(np.diag(M) / m)
        if weighted[int(np.argmax(np.abs(weighted)))] < 0.0:
            v = -v
        out.append(
            {
                "frequency_rad_s": math.sqrt(max(float(w2[j]), 0.0)),
                "heave": float(v[0]),
                "roll": float(v[1]),
                "pitch": float(v[2]),
            }
        )
    return out


def modal_structure(case, mode: int = 0) -> tuple[float, float, float]:
    """The one-degree-of-freedom structure a TMD at ``case.tmd.position`` sees in the
    out-of-plane mode ``mode`` (0: the lowest): ``(m, k, b)`` in kg, N/m, N s/m.

    With the mode shape ``v`` and the TMD point's out-of-plane motion per unit modal
    coordinate ``h = heave + roll r_y - pitch r_x`` (m), the modal mass is
    ``v^T M v / h^2``, the stiffness ``w^2`` times it and the damping ``v^T C v / h^2``
    with ``C = diag(b_r, c_r, c_r)`` (the air on the translation and on the rotation).

    Raises
    ------
    ConfigError
        Key ``tmd.position`` if the mode does not move the TMD's point (a node line).
    """
    modes = out_of_plane_modes(case)
    md = modes[mode]
    rx, ry = case.tmd.position
    h = md["heave"] + md["roll"] * ry - md["pitch"] * rx
    if abs(h) < 1e-9:
        raise ConfigError(
            "tmd.position",
            f"{list(case.tmd.position)} m lies on a node line of the out-of-plane mode at "
            f"{md['frequency_rad_s']:.4g} rad/s: a TMD there cannot act on it",
        )
    ix, iy, _ = case.platform_inertia
    v = np.array([md["heave"], md["roll"], md["pitch"]])
    mm = float(case.platform_mass * v[0] ** 2 + ix * v[1] ** 2 + iy * v[2] ** 2)
    cm = float(case.air_damping * v[0] ** 2 + case.rotational_damping * (v[1] ** 2 + v[2] ** 2))
    m_eff = mm / (h * h)
    return m_eff, md["frequency_rad_s"] ** 2 * m_eff, cm / (h * h)
