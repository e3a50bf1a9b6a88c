"""The linearised model (eqs. 15-16): the paper's 2-DOF TMD system with the cables
replaced by their stiffness at z = 0, ``k_e = sum(pt_i / l0_i)`` (the linearised
cable damping is zero), plus air damping.  Same states and parameters as
:mod:`~cdpr_tmd.model.systems.out_of_plane` (``model.kind = "linear"``); the table is
one entry, k_e, whose spring pulls on ``z1 - z_b`` under a moving frame (``[base]``)."""

from __future__ import annotations

import numpy as np
from numba import njit

from cdpr_tmd.errors import ConfigError
from cdpr_tmd.model.systems import out_of_plane as nl
from cdpr_tmd.model.systems.spec import Packed, System, pad_field_major

#: The table: one entry, the linearised cable stiffness k_e (N/m), so that the frame's
#: motion reaches the spring as it reaches the nonlinear model's cables (the kernel hands
#: the entries ``z1 - z_b``; ``System.base_states``).  An inert entry has k_e = 0.
TABLE_FIELDS = ("k_e",)
TABLE_PAD = (0.0,)


@njit(cache=True, inline="always", error_model="numpy")
def spring_force(y, p, e):
    """The linearised cables' force ``k_e z1`` (N, along +z) of the entry ``e = (k_e,)``."""
    return (e[0] * y[0],)


@njit(cache=True, inline="always", error_model="numpy")
def spring_energy(y, p, e):
    """The linearised cables' energy ``k_e z1^2 / 2`` (J)."""
    return 0.5 * e[0] * y[0] * y[0]


@njit(cache=True, inline="always", error_model="numpy")
def rhs(t, y, p, fe, s):
    z1, v1, z2, v2 = y
    f = s[0] + p[nl.BR] * v1
    return nl.tmd_rhs(z1, v1, z2, v2, f, p, fe)


@njit(cache=True, inline="always", error_model="numpy")
def energy(y, p, se):
    return nl.tmd_energy(y, p) + se


@njit(cache=True, inline="always", error_model="numpy")
def band_energy(b, p, sb):
    return 0.5 * p[nl.KLIN] * b * b


def check_linear(case) -> None:
    """The linear model needs a stiffness: a ConfigError naming ``robot.pretension`` if
    ``k_e = sum(pt / l0)`` is zero."""
    if case.cables().linear_stiffness() <= 0.0:
        raise ConfigError(
            "robot.pretension",
            "the linear model's stiffness sum(pt/l0) is zero: pretension must be > 0",
        )


def pack(case) -> Packed:
    """The nonlinear model's initial state and parameters, and the table row ``[k_e]``
    (the very k_lin of the parameter vector)."""
    pk = nl.pack(case)
    return Packed(pk.y0, pk.params, np.array([pk.params[nl.KLIN]]))


def pad_table(rows: list[np.ndarray]) -> np.ndarray:
    """The rows ``[k_e]`` as one array (n, 1)."""
    return pad_field_major(rows, TABLE_PAD)


def rhs_numpy(case):
    """Eqs. (15)-(16) in NumPy, k_e computed from the rest lengths and pretensions (the
    spring on ``z1 - zb``, the frame's displacement; the air damping on ``v1``)."""
    cs = case.cables()
    k_e = float(np.sum(cs.pretension / cs.rest_lengths))

    def f(t, y, fe=0.0, zb=0.0, vb=0.0):
        return nl._tmd_numpy(case, y, k_e * (y[0] - zb) + case.air_damping * y[1], fe)

    return f


def energy_numpy(case):
    cs = case.cables()
    k_e = float(np.sum(cs.pretension / cs.rest_lengths))
    return lambda y: nl._tmd_energy_numpy(case, y) + 0.5 * k_e * y[0] ** 2


SYSTEM = System(
    kind="linear",
    doc=__doc__.split("\n\n")[0],
    states=nl.STATES,
    state_units=nl.UNITS,
    params=nl.PARAMS,
    work_estimate=nl.work_estimate,
    watched=0,
    passive=True,
    rhs=rhs,
    energy=energy,
    band_energy=band_energy,
    table_fields=TABLE_FIELDS,
    table_pad=TABLE_PAD,
    entry_force=spring_force,
    entry_energy=spring_energy,
    table_sizes=(1,),  # always one entry: the summed stiffness
    base_states=("z1", "v1"),
    pack=pack,
    pad_table=pad_table,
    rhs_numpy=rhs_numpy,
    energy_numpy=energy_numpy,
    module=__name__,
    sources=(nl.__name__,),
    check_case=check_linear,
    linearised=True,
)
