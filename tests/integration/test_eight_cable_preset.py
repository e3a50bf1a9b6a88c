"""The 8-cable electromagnetic-TMD preset of docs/eight_cable_em.md: it loads as an
8-cable robot with an electromagnetic TMD, its TMD is Den Hartog's tuning for the
linearised platform, the EM TMD shortens the settling time by far, and its energy
accounts close."""

from __future__ import annotations

from importlib import resources

import pytest

from cdpr_tmd import simulate
from cdpr_tmd.config import load_case
from cdpr_tmd.model.electromagnetic import energy_accounts
from cdpr_tmd.model.linear import den_hartog, linear_parameters

PRESET = str(resources.files("cdpr_tmd").joinpath("data/eight_cable_em.toml"))


def test_the_preset_is_an_eight_cable_robot_with_den_hartog_em_tmd():
    case = load_case(PRESET)
    assert case.robot.n_cables == 8
    assert case.tmd.kind == "electromagnetic" and case.system_kind == "nonlinear_em"
    lp = linear_parameters(case.without_tmd())
    dh = den_hartog(lp.m_e, lp.k_e, case.tmd.mass)
    assert case.tmd.stiffness == pytest.approx(dh.stiffness, rel=1e-3)
    t = case.tmd
    assert t.force_constant**2 / (t.coil_resistance + t.load_resistance) == pytest.approx(
        dh.damping, rel=1e-3
    )


@pytest.mark.slow
def test_the_em_tmd_settles_the_platform_and_its_energy_balance_closes():
    case = load_case(PRESET)
    with_tmd = simulate(case)
    without = simulate(case.without_tmd())
    assert with_tmd.settled and without.settled
    assert with_tmd.settling_time < 0.05 * without.settling_time
    acc = energy_accounts(with_tmd.energy_initial, with_tmd.energy_final, with_tmd.final_state)
    assert acc["harvested_energy"] > 0.0 and acc["coil_loss"] > 0.0
    assert abs(acc["balance_residual"]) < 1e-5 * with_tmd.energy_initial
