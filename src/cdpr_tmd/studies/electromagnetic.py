"""The electromagnetic TMD study: settling time and harvested energy against the load
resistance R_l, without and with Coulomb friction in the TMD's guide
(``docs/electromagnetic.md``).

The TMD is the configured one made electromagnetic (``tmd.force_constant``,
``tmd.coil_resistance``, ``tmd.inductance``, ``tmd.friction_velocity``), with the
parasitic mechanical damping ``electromagnetic.parasitic_damping`` and the stiffness
of :func:`study_tmd`.  Every simulation of the study (the R_l grid twice, the two
responses at the R_l that gives Den Hartog's damping, and the platform without a TMD)
is one :func:`~cdpr_tmd.numerics.engine.simulate_batch` call.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence

import numpy as np
import xarray as xr

from cdpr_tmd.model.case import Case
from cdpr_tmd.model.electromagnetic import ACCOUNT_KEYS
from cdpr_tmd.model.linear import linear_parameters
from cdpr_tmd.model.systems.out_of_plane_em import ACCOUNTS
from cdpr_tmd.model.tunings import closed_form_tunings
from cdpr_tmd.numerics.engine import SETTLED
from cdpr_tmd.numerics.status import O_E0, O_E_END
from cdpr_tmd.studies.runner import LOCAL, Backend, case_key, study_key
from cdpr_tmd.studies.store import Schema, provenance
from cdpr_tmd.studies.sweep import STATUS_ATTRS

#: What a electromagnetic results file holds (checked on every open).
SCHEMA = Schema(
    {
        **dict.fromkeys(
            (
                "settling_time",
                "certified_time",
                "status",
                "peak",
                "t_end",
                "energy_initial",
                "energy_final",
                "harvested_energy",
                "coil_loss",
                "friction_loss",
                "other_loss",
                "balance_residual",
            ),
            ("friction", "load_resistance"),
        ),
        "coil_damping": ("load_resistance",),
        "settling_time_den_hartog": ("friction",),
        "harvested_energy_den_hartog": ("friction",),
        "settling_time_no_tmd": (),
        "status_no_tmd": (),
        "friction": ("friction",),
        "load_resistance": ("load_resistance",),
    },
    (
        "pose_x",
        "pose_y",
        "tmd_mass",
        "tmd_stiffness",
        "force_constant",
        "coil_resistance",
        "den_hartog_damping",
        "den_hartog_stiffness",
        "den_hartog_load_resistance",
    ),
)  # fmt: skip

#: The energy accounts written per simulation (:data:`ACCOUNT_KEYS`), with their long names.
ACCOUNT_NAMES = dict(
    zip(
        ACCOUNT_KEYS,
        (
            "energy dissipated in the load resistance R_l (harvested)",
            "energy dissipated in the coil resistance R_c",
            "energy dissipated by friction in the TMD guide",
            "energy dissipated by air, cable dampers and the parasitic b_a",
        ),
        strict=True,
    )
)


def den_hartog_damping(case: Case) -> tuple[float, float]:
    """Den Hartog's tuning ``(k_a N/m, b_a N s/m)`` for ``case.tmd.mass`` on the
    linearised platform at the case's pose (:mod:`cdpr_tmd.model.tunings`)."""
    lp = linear_parameters(case.without_tmd())
    t = closed_form_tunings(lp.m_e, lp.k_e, case.tmd.mass)["den_hartog"]
    return float(t.stiffness), float(t.damping)


def load_resistance_for(case: Case, damping: float) -> float:
    """The load resistance (ohm) at which the TMD's total viscous damping
    ``b_a + K^2 / (R_c + R_l)`` equals ``damping`` (N s/m); NaN if no R_l >= 0 does."""
    t = case.tmd
    need = damping - t.damping
    if need <= 0.0 or t.force_constant == 0.0:
        return math.nan
    r_l = t.force_constant**2 / need - t.coil_resistance
    return r_l if r_l >= 0.0 else math.nan


def study_tmd(case: Case, parasitic_damping: float, tuning: str = "den_hartog") -> Case:
    """``case`` with its TMD made electromagnetic, its mechanical damping the parasitic
    ``parasitic_damping`` (N s/m), and its stiffness Den Hartog's for its mass
    (``tuning="den_hartog"``) or the configured one (``"configured"``)."""
    k_a = den_hartog_damping(case)[0] if tuning == "den_hartog" else case.tmd.stiffness
    tmd = dataclasses.replace(
        case.tmd, enabled=True, kind="electromagnetic", stiffness=k_a, damping=parasitic_damping
    )
    return case.replace(tmd=tmd)


def em_cases(case: Case, load_resistances: Sequence[float], friction: float) -> list[Case]:
    """``case`` (an electromagnetic TMD) at each load resistance (ohm) with the Coulomb
    friction ``friction`` (N)."""
    return [
        case.replace(
            tmd=dataclasses.replace(case.tmd, load_resistance=float(r), friction=float(friction))
        )
        for r in load_resistances
    ]


def em_key(case: Case, load_resistances, frictions, tuning: str, config_toml: str) -> str:
    """The study key of an electromagnetic study (its inputs and the engine's source)."""
    return study_key(
        "electromagnetic", case_key(case), np.asarray(load_resistances, dtype=float),
        np.asarray(frictions, dtype=float), tuning, config_toml,
    )  # fmt: skip


def run_em_study(
    case: Case,
    load_resistances: Sequence[float],
    friction: float,
    *,
    parasitic_damping: float = 0.0,
    tuning: str = "den_hartog",
    config_toml: str = "",
    created: str = "",
    progress: Callable[[int], None] | None = None,
    backend: Backend = LOCAL,
) -> xr.Dataset:
    """Settling time and energy accounts of an electromagnetic TMD over a grid of load
    resistances, without and with friction (study ``"electromagnetic"``).

    Parameters
    ----------
    case : Case
        Pose, cables, excitation, settling, solver and the TMD's mass, stiffness, coil
        (K, R_c, L) and friction regularisation (any ``tmd.kind``: see
        :func:`study_tmd`).
    load_resistances : sequence of float
        R_l, ohm (> 0).
    friction : float
        F_c of the curves with friction, N.
    parasitic_damping : float
        The TMD's mechanical damping b_a, N s/m.
    tuning : {"den_hartog", "configured"}
        The TMD stiffness (:func:`study_tmd`).
    config_toml, created : str
        Provenance.
    progress : callable, optional
        ``progress(n)`` after simulations.

    Returns
    -------
    xarray.Dataset
        Over (``friction``, ``load_resistance``): ``settling_time`` (s, NaN if not
        settled), ``certified_time`` (s), ``status``, ``peak`` (m), ``t_end`` (s),
        ``energy_initial``, ``energy_final`` (J), the accounts of
        :data:`ACCOUNT_NAMES` (J, from t = 0 to t_end) and ``balance_residual`` (J);
        over ``load_resistance``: ``coil_damping`` ``K^2 / (R_c + R_l)`` (N s/m);
        scalars ``settling_time_no_tmd``, ``status_no_tmd`` and, over ``friction``,
        ``settling_time_den_hartog``, ``harvested_energy_den_hartog`` (the responses at
        ``den_hartog_load_resistance``); attributes: provenance, the TMD's values, Den
        Hartog's ``den_hartog_stiffness`` and ``den_hartog_damping`` and the
        ``den_hartog_load_resistance`` (ohm, NaN if out of reach).
    """
    rl = np.asarray(load_resistances, dtype=float)
    frictions = np.array([0.0, float(friction)])
    em = study_tmd(case, parasitic_damping, tuning)
    k_dh, b_dh = den_hartog_damping(em)
    r_dh = load_resistance_for(em, b_dh)
    cases: list[Case] = []
    for f in frictions:
        cases += em_cases(em, rl, f)
    n_grid = len(cases)
    if math.isfinite(r_dh):
        cases += [em_cases(em, [r_dh], f)[0] for f in frictions]
    cases.append(em.without_tmd())
    res = backend(cases, progress=progress)
    shape = (frictions.size, rl.size)
    fs = res.final_state
    e0 = res.raw[:, O_E0]
    e_end = res.raw[:, O_E_END]
    grid = slice(0, n_grid)

    def g(a: np.ndarray) -> np.ndarray:
        return np.asarray(a[grid]).reshape(shape)

    accounts = {name: g(fs[:, j]) for name, j in zip(ACCOUNT_NAMES, ACCOUNTS, strict=True)}
    residual = g(e0 - e_end) - sum(accounts.values())
    if math.isfinite(r_dh):
        dh = slice(n_grid, n_grid + 2)
        ts_dh = res.settling_time[dh]
        harv_dh = fs[dh, ACCOUNTS[0]]
    else:
        ts_dh = harv_dh = np.full(2, np.nan)
    dims = ("friction", "load_resistance")
    t = em.tmd
    data = {
        "settling_time": (dims, g(res.settling_time),
                          {"units": "s", "long_name": "settling time (NaN: not settled)"}),
        "certified_time": (dims, g(res.certified_time),
                           {"units": "s", "long_name": "certified settling time"}),
        "status": (dims, g(res.status).astype(np.int32), STATUS_ATTRS),
        "peak": (dims, g(res.peak), {"units": "m", "long_name": "peak |z1|"}),
        "t_end": (dims, g(res.t_end), {"units": "s", "long_name": "end of the integration"}),
        "energy_initial": (dims, g(e0), {"units": "J", "long_name": "energy after the impulse"}),
        "energy_final": (dims, g(e_end), {"units": "J", "long_name": "energy at t_end"}),
        **{n: (dims, a, {"units": "J", "long_name": ACCOUNT_NAMES[n] + " up to t_end"})
           for n, a in accounts.items()},
        "balance_residual": (dims, residual, {
            "units": "J", "long_name": "energy_initial - energy_final - the accounts"}),
        "coil_damping": ("load_resistance", t.force_constant**2 / (t.coil_resistance + rl),
                         {"units": "N s/m", "long_name": "K^2 / (R_c + R_l)"}),
        "settling_time_den_hartog": ("friction", ts_dh, {
            "units": "s", "long_name": "settling time at den_hartog_load_resistance"}),
        "harvested_energy_den_hartog": ("friction", harv_dh, {
            "units": "J", "long_name": "harvested energy at den_hartog_load_resistance"}),
        "settling_time_no_tmd": ((), float(res.settling_time[-1]), {"units": "s"}),
        "status_no_tmd": ((), np.int32(res.status[-1]), STATUS_ATTRS),
    }  # fmt: skip
    key = em_key(case, rl, frictions, tuning, config_toml)
    return xr.Dataset(
        data,
        coords={
            "friction": (
                "friction",
                frictions,
                {"units": "N", "long_name": "Coulomb friction F_c"},
            ),
            "load_resistance": (
                "load_resistance",
                rl,
                {"units": "ohm", "long_name": "load resistance R_l"},
            ),
        },  # fmt: skip
        attrs={
            **provenance("electromagnetic", key, config_toml, created),
            "pose_x": case.x,
            "pose_y": case.y,
            "platform_mass": case.platform_mass,
            "tmd_mass": t.mass,
            "tmd_stiffness": t.stiffness,
            "tmd_parasitic_damping": t.damping,
            "force_constant": t.force_constant,
            "coil_resistance": t.coil_resistance,
            "inductance": t.inductance,
            "friction_velocity": t.friction_velocity,
            "tuning": tuning,
            "den_hartog_stiffness": k_dh,
            "den_hartog_damping": b_dh,
            "den_hartog_load_resistance": r_dh,
            "n_simulations": len(cases),
        },
    )


def em_optimum(ds: xr.Dataset) -> dict:
    """The optima of an electromagnetic study, JSON-ready (SI units).

    Returns
    -------
    dict
        ``settling_time_no_tmd`` (s), the Den Hartog values (``den_hartog_stiffness``
        N/m, ``den_hartog_damping`` N s/m, ``den_hartog_load_resistance`` ohm) and
        ``curves``: one dict per friction (``friction`` N) with the settling-optimal
        ``optimum_load_resistance`` (ohm, the grid point of shortest settling time;
        None if none settled), its ``optimum_settling_time`` (s), ``harvested_energy``
        there (J) and ``harvested_fraction`` (of the initial energy), its
        ``optimum_coil_damping`` (N s/m), whether it lies on the grid's edge
        (``optimum_at_edge``), the harvest-optimal ``best_harvest_load_resistance`` (ohm)
        with its ``best_harvested_energy`` (J) and ``settling_time_at_best_harvest``
        (s), the responses at Den Hartog's R_l (``settling_time_den_hartog`` s,
        ``harvested_energy_den_hartog`` J), ``reduction_percent`` against no TMD at the
        optimum, ``n_not_settled`` and the largest ``max_balance_residual`` relative to
        the initial energy.
    """

    def num(v) -> float | None:
        v = float(v)
        return v if math.isfinite(v) else None

    rl = ds["load_resistance"].values
    t0 = float(ds["settling_time_no_tmd"].values)
    curves = []
    for j, f in enumerate(ds["friction"].values.tolist()):
        ts = ds["settling_time"].values[j]
        harv = ds["harvested_energy"].values[j]
        e0 = ds["energy_initial"].values[j]
        st = ds["status"].values[j]
        ok = (st == SETTLED) & np.isfinite(ts)
        c: dict = {"friction": f, "n_not_settled": int(np.sum(~ok))}
        if ok.any():
            i = int(np.nanargmin(np.where(ok, ts, np.inf)))
            c.update(
                optimum_load_resistance=float(rl[i]),
                optimum_settling_time=float(ts[i]),
                optimum_coil_damping=float(ds["coil_damping"].values[i]),
                optimum_at_edge=bool(i in (0, rl.size - 1)),
                harvested_energy=float(harv[i]),
                harvested_fraction=float(harv[i] / e0[i]),
                reduction_percent=num(100.0 * (1.0 - ts[i] / t0)) if math.isfinite(t0) else None,
            )
        else:
            c.update(optimum_load_resistance=None, optimum_settling_time=None)
        k = int(np.nanargmax(np.where(np.isfinite(harv), harv, -np.inf)))
        c.update(
            best_harvest_load_resistance=float(rl[k]),
            best_harvested_energy=float(harv[k]),
            settling_time_at_best_harvest=num(ts[k]),
            settling_time_den_hartog=num(ds["settling_time_den_hartog"].values[j]),
            harvested_energy_den_hartog=num(ds["harvested_energy_den_hartog"].values[j]),
            max_balance_residual=float(np.nanmax(np.abs(ds["balance_residual"].values[j]) / e0)),
        )
        curves.append(c)
    return {
        "settling_time_no_tmd": num(t0),
        "den_hartog_stiffness": float(ds.attrs["den_hartog_stiffness"]),
        "den_hartog_damping": float(ds.attrs["den_hartog_damping"]),
        "den_hartog_load_resistance": num(ds.attrs["den_hartog_load_resistance"]),
        "curves": curves,
    }
