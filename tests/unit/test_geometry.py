"""Geometry (inverse kinematics, workspace limits) and the cable laws of Section II.

Truth used here: closed-form lengths of the paper's square robot, the two-point
laws evaluated by hand (ERRATA gives 14568 N/m and 0.6938 N s/m at 0.6364 m), and
finite differences of the cable potential / of the cable length along a path.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cdpr_tmd import Case, ConfigError, LinearLaw, PlanarCDPR, PoseError, load_case
from cdpr_tmd.model.cables import (
    CableSet,
    damper_force_z,
    potential_energy,
    spring_force_z,
    stretch,
)

PAPER_L0 = 0.45 * math.sqrt(2.0)  # centre pose: from (0.5, 0.5) to (0.05, 0.05)

# Cable order of the paper robot: corners (+,+), (-,+), (-,-), (+,-).
# x -> -x swaps cables 1<->2 and 3<->4; y -> -y swaps 1<->4 and 2<->3.
PERM_X = [1, 0, 3, 2]
PERM_Y = [3, 2, 1, 0]


# --------------------------------------------------------------------------------------
# Geometry
# --------------------------------------------------------------------------------------
def test_centre_pose_has_four_equal_cables():
    l0 = Case.paper().rest_lengths()
    assert l0.shape == (4,)
    np.testing.assert_allclose(l0, 0.6364, atol=1e-4)
    np.testing.assert_allclose(l0, PAPER_L0, rtol=1e-14)


def test_rest_lengths_match_hand_computed_distances():
    robot = PlanarCDPR.paper()
    rng = np.random.default_rng(0)
    fa = np.array([[0.5, 0.5], [-0.5, 0.5], [-0.5, -0.5], [0.5, -0.5]])
    pa = 0.1 * fa
    for x, y in rng.uniform(-0.44, 0.44, size=(50, 2)):
        expect = [math.dist(f, (p[0] + x, p[1] + y)) for f, p in zip(fa, pa, strict=True)]
        np.testing.assert_allclose(robot.rest_lengths(x, y), expect, rtol=1e-14)


@pytest.mark.parametrize(
    "pose",
    [(0.5, 0.0), (-0.5, 0.0), (0.0, 0.47), (0.46, 0.0), (1.0, 1.0), (0.45, 0.45), (-0.45, 0.45)],
)
def test_poses_outside_the_workspace_raise_pose_error(pose):
    robot = PlanarCDPR.paper()
    with pytest.raises(PoseError) as info:
        robot.rest_lengths(*pose)
    assert isinstance(info.value, ConfigError)  # the CLI maps ConfigError to exit status 2
    assert "pose.x" in str(info.value)
    # The same pose through the Case API.
    with pytest.raises(PoseError):
        Case.paper().at_pose(*pose)


def test_corner_pose_reports_a_zero_cable_length():
    # At (0.45, 0.45) the platform corner sits on the frame anchor: length 0.
    with pytest.raises(PoseError, match="length reaches zero"):
        PlanarCDPR.paper().rest_lengths(0.45, 0.45)


def test_reach_and_edge_pose():
    robot = PlanarCDPR.paper()
    assert robot.reach() == pytest.approx((-0.45, 0.45, -0.45, 0.45), abs=1e-15)
    # On the edge (platform side on the frame side) the pose is still valid.
    l0 = robot.rest_lengths(0.45, 0.0)
    np.testing.assert_allclose(l0[[0, 3]], 0.45, rtol=1e-14)
    np.testing.assert_allclose(l0[[1, 2]], math.hypot(0.9, 0.45), rtol=1e-14)


@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_non_finite_pose_is_a_config_error(bad):
    with pytest.raises(ConfigError, match="pose.x"):
        PlanarCDPR.paper().rest_lengths(bad, 0.0)


def test_rest_lengths_symmetric_under_reflections():
    robot = PlanarCDPR.paper()
    rng = np.random.default_rng(1)
    for x, y in rng.uniform(-0.44, 0.44, size=(40, 2)):
        l0 = robot.rest_lengths(x, y)
        np.testing.assert_allclose(robot.rest_lengths(-x, y), l0[PERM_X], rtol=1e-15)
        np.testing.assert_allclose(robot.rest_lengths(x, -y), l0[PERM_Y], rtol=1e-15)
        # ... and under the diagonal reflection x <-> y of the square (cables 2 <-> 4).
        np.testing.assert_allclose(robot.rest_lengths(y, x), l0[[0, 3, 2, 1]], rtol=1e-15)


@pytest.mark.slow
def test_eight_cable_layout_from_config(tmp_path):
    """An 8-cable robot (corners plus edge midpoints) read from a TOML file."""
    fa = [[0.5, 0.5], [0.0, 0.5], [-0.5, 0.5], [-0.5, 0.0]]
    fa += [[-0.5, -0.5], [0.0, -0.5], [0.5, -0.5], [0.5, 0.0]]
    pa = [[0.1 * a, 0.1 * b] for a, b in fa]
    pts = [40.0 + 2.0 * i for i in range(8)]
    text = (
        "[robot]\n"
        f"frame_anchors = {fa}\n"
        f"platform_anchors = {pa}\n"
        f"pretension = {pts}\n"
        "air_damping = 0.3\n"
        "[pose]\nx = 0.1\ny = -0.2\n"
        "[tmd]\nenabled = false\n"
    )
    path = tmp_path / "eight.toml"
    path.write_text(text, encoding="utf-8")
    case = load_case(path)
    assert case.robot.n_cables == 8
    expect = [math.dist(f, (p[0] + 0.1, p[1] - 0.2)) for f, p in zip(fa, pa, strict=True)]
    np.testing.assert_allclose(case.rest_lengths(), expect, rtol=1e-14)
    cables = case.cables()
    np.testing.assert_allclose(cables.pretension, pts)
    k_expect = 30000.0 + (5000.0 - 30000.0) / 0.95 * (np.array(expect) - 0.05)
    np.testing.assert_allclose(cables.stiffness, k_expect, rtol=1e-12)
    assert case.natural_frequency() == pytest.approx(
        math.sqrt(sum(p / l for p, l in zip(pts, expect, strict=True))), rel=1e-13
    )

    from cdpr_tmd import simulate

    result = simulate(case)
    assert result.settled
    assert 0.0 < result.settling_time < result.t_end
    assert result.energy_initial == pytest.approx(0.5, rel=1e-14)  # J^2 / (2 m_e)


def test_robot_needs_matching_and_non_degenerate_anchors():
    with pytest.raises(ConfigError, match="robot.platform_anchors"):
        PlanarCDPR(((0.5, 0.5), (-0.5, 0.5), (0.0, -0.5)), ((0.0, 0.0), (0.0, 0.0)))
    with pytest.raises(ConfigError, match="robot.frame_anchors"):
        PlanarCDPR(((0.0, 0.0), (0.5, 0.5), (1.0, 1.0)), ((0.0, 0.0),) * 3)


# --------------------------------------------------------------------------------------
# Cable laws (eqs. 1-2 and Table I, see ERRATA)
# --------------------------------------------------------------------------------------
def test_two_point_laws_at_the_centre_pose():
    cables = Case.paper().cables()
    # Lines through (0.05, 30000)-(1, 5000) and (0.05, 0.2)-(1, 1) evaluated by hand.
    k_hand = 30000.0 - 25000.0 / 0.95 * (PAPER_L0 - 0.05)
    b_hand = 0.2 + 0.8 / 0.95 * (PAPER_L0 - 0.05)
    np.testing.assert_allclose(cables.stiffness, k_hand, rtol=1e-13)
    np.testing.assert_allclose(cables.damping, b_hand, rtol=1e-13)
    np.testing.assert_allclose(cables.stiffness, 14568.0, atol=1.0)  # ERRATA: 14568 N/m
    np.testing.assert_allclose(cables.damping, 0.6938, atol=5e-5)  # ERRATA: 0.6938 N s/m


def test_table_I_preset():
    case = load_case(overrides=["cable.stiffness=table_I", 'cable.damping="table_I"'])
    cables = case.cables()
    np.testing.assert_array_equal(cables.stiffness, 12840.0)
    np.testing.assert_array_equal(cables.damping, 0.7148)
    # Constant: the same away from the centre.
    far = case.at_pose(0.3, -0.2).cables()
    np.testing.assert_array_equal(far.stiffness, 12840.0)
    np.testing.assert_array_equal(far.damping, 0.7148)


def test_law_from_config_forms():
    base = Case.paper()
    pts = load_case(overrides=["cable.stiffness={points=[[0.05, 30000.0], [1.0, 5000.0]]}"])
    np.testing.assert_allclose(pts.cables().stiffness, base.cables().stiffness, rtol=1e-15)
    lin = load_case(overrides=["cable.stiffness={slope=-1000.0, intercept=2000.0}"])
    np.testing.assert_allclose(lin.cables().stiffness, 2000.0 - 1000.0 * PAPER_L0, rtol=1e-14)
    const = load_case(overrides=["cable.stiffness=777"])
    np.testing.assert_array_equal(const.cables().stiffness, 777.0)


def _some_cable():
    return 0.6364, 14568.0, 50.0, 0.6938  # l0, k, pt, b


def test_spring_force_closed_form():
    l0, k, pt, _ = _some_cable()
    for z in (-0.2, -0.05, -1e-3, 1e-6, 2e-3, 0.07, 0.3):
        L = math.sqrt(l0**2 + z**2)
        expect = (k * (L - l0) + pt) * math.sin(math.atan(z / l0))  # eq. (7) as printed
        assert spring_force_z(z, l0, k, pt) == pytest.approx(expect, rel=1e-9)


def test_spring_force_is_derivative_of_potential():
    l0, k, pt, _ = _some_cable()
    for z in (-0.1, -0.01, 0.003, 0.02, 0.05, 0.2):
        h = 1e-6 * max(abs(z), 1e-3)
        fd = (potential_energy(z + h, l0, k, pt) - potential_energy(z - h, l0, k, pt)) / (2 * h)
        # Central difference: truncation ~h^2 U''', round-off ~eps U / h; both << 1e-7 here.
        assert spring_force_z(z, l0, k, pt) == pytest.approx(fd, rel=1e-7)


def test_cable_set_potential_derivative_at_an_asymmetric_pose():
    cables = Case.paper().at_pose(0.3, -0.1).cables()
    z = np.linspace(-0.08, 0.08, 17)
    h = 1e-7
    fd = (cables.potential(z + h) - cables.potential(z - h)) / (2 * h)
    np.testing.assert_allclose(cables.spring_force(z), fd, rtol=1e-6, atol=1e-8)
    # Small-amplitude stiffness is sum(pt / l0) (the slope at z = 0).
    k_lin = (cables.spring_force(1e-7) - cables.spring_force(-1e-7)) / 2e-7
    assert k_lin == pytest.approx(cables.linear_stiffness(), rel=1e-6)
    assert cables.linear_stiffness() == pytest.approx(
        float(np.sum(50.0 / cables.rest_lengths)), rel=1e-15
    )


def test_potential_closed_form_and_small_z_accuracy():
    l0, k, pt, _ = _some_cable()
    z = 0.05
    s = math.sqrt(l0**2 + z**2) - l0
    assert potential_energy(z, l0, k, pt) == pytest.approx(0.5 * k * s * s + pt * s, rel=1e-12)
    # At tiny z, L - l0 = z^2 / (2 l0) (1 - z^2/(4 l0^2) + ...), free of cancellation.
    for z in (1e-9, 1e-6):
        assert stretch(z, l0) == pytest.approx(z * z / (2 * l0), rel=1e-12)
        assert potential_energy(z, l0, k, pt) == pytest.approx(pt * z * z / (2 * l0), rel=1e-9)


def test_damper_force_is_axial_damper_projected():
    l0, _, _, b = _some_cable()
    for z, zdot in ((0.02, 0.7), (-0.05, 1.3), (0.1, -0.4), (0.0, 2.0), (1e-4, 0.01)):
        L = math.sqrt(l0**2 + z**2)
        dLdt = z * zdot / L
        assert damper_force_z(z, zdot, l0, b) == pytest.approx(b * dLdt * z / L, rel=1e-13)
        # dL/dt from a central difference along the path z(t) = z + zdot t, with the
        # elongation written as z^2 / (L + l0) so that no digits cancel at small z.
        dt = 1e-6

        def elong(t, z=z, zdot=zdot):
            zt = z + zdot * t
            return zt * zt / (math.sqrt(l0**2 + zt * zt) + l0)

        fd = (elong(dt) - elong(-dt)) / (2 * dt)
        projected = b * fd * (z / L)
        assert damper_force_z(z, zdot, l0, b) == pytest.approx(projected, rel=1e-6, abs=1e-15)


def test_cable_set_sums_cables():
    cs = CableSet(
        rest_lengths=np.array([0.3, 0.5, 0.9]),
        stiffness=np.array([20000.0, 10000.0, 3000.0]),
        damping=np.array([0.4, 0.6, 1.0]),
        pretension=np.array([10.0, 50.0, 80.0]),
    )
    z, v = 0.04, -0.3
    f = sum(
        spring_force_z(z, cs.rest_lengths[i], cs.stiffness[i], cs.pretension[i]) for i in range(3)
    )
    d = sum(damper_force_z(z, v, cs.rest_lengths[i], cs.damping[i]) for i in range(3))
    assert float(cs.spring_force(z)) == pytest.approx(f, rel=1e-15)
    assert float(cs.damper_force(z, v)) == pytest.approx(d, rel=1e-15)


def test_negative_law_values_are_rejected():
    with pytest.raises(ConfigError, match="cable.stiffness"):
        Case.paper().replace(stiffness=LinearLaw.constant(-5.0))
    with pytest.raises(ConfigError, match="cable.damping"):
        Case.paper().replace(damping=LinearLaw.constant(-0.1))
