"""Models own their names and rules (issue 16, item 5): ``Case`` knows no model by
name, each model's declaration says when it is selected and which ``Case`` fields it
needs, its parameter vector is built from its declaration by name, and the TMD stroke
has one definition for every model and every TMD, with a warning per TMD."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cdpr_tmd import TMD, Case
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.model import case as case_module
from cdpr_tmd.model.systems import candidates, get_system, select, systems
from cdpr_tmd.model.systems.spec import indices, vector
from cdpr_tmd.model.validity import (
    STROKE_FRACTION_OF_FRAME,
    frame_span,
    tmd_strokes,
    validity_warnings,
)

EM = TMD(0.057, 22.6, 0.25, True, kind="electromagnetic")


def _string_literals(path: Path) -> set[str]:
    """The string constants of a module's code, docstrings left out."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    docs = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.FunctionDef, ast.ClassDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                docs.add(id(first.value))
    return {n.value for n in ast.walk(tree)
            if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docs}  # fmt: skip


def test_case_names_no_model():
    names = _string_literals(Path(case_module.__file__))
    assert not names & set(systems()), names & set(systems())
    for gone in ("EM_SYSTEM_KINDS", "MULTI_TMD_KINDS", "RIGID_BODY_KIND", "tmd_capacity"):
        assert not hasattr(case_module, gone)


def test_no_model_imports_from_case():
    folder = Path(case_module.__file__).with_name("systems")
    for f in folder.glob("*.py"):
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom):
                assert node.module != "cdpr_tmd.model.case", f.name


def test_each_model_is_selected_by_its_own_kind_for_what_it_takes():
    for kind, s in systems().items():
        for tmd_kind in s.tmd_kinds:
            for n in range(1, s.max_tmds + 1):
                if tmd_kind != "mechanical" and n > 1:
                    continue
                assert select(kind, tmd_kind, n) is s, (kind, tmd_kind, n)


def test_variants_are_selected_from_their_declarations():
    em = [s for s in candidates("nonlinear") if "electromagnetic" in s.tmd_kinds]
    assert Case.paper().replace(tmd=EM).system is em[0]
    for n in (2, 3):
        s = Case.paper().with_tmds([TMD()] * n).system
        assert s.variant_of == "nonlinear" and s.max_tmds == n  # the smallest that fits
    assert Case.paper().replace(tmd=EM).without_tmd().system_kind == "nonlinear"


@pytest.mark.parametrize(
    ("make", "key"),
    [(lambda: Case.paper().replace(tmd=EM, model="linear"), "tmd.kind"),
     (lambda: Case.paper().replace(model="linear").with_tmds([TMD(), TMD()]), "model.kind"),
     (lambda: Case.paper().replace(model="translational_3dof").with_tmds([TMD()] * 2),
      "model.kind"),
     (lambda: Case.paper().replace(tmd=TMD(position=(0.01, 0.0))), "tmd.position")],
)  # fmt: skip
def test_what_no_model_takes_is_refused_naming_the_key(make, key):
    with pytest.raises(ConfigError) as info:
        make()
    assert info.value.key == key


def test_the_fields_a_model_needs_are_its_declaration():
    """Equilibrium tensions where a model declares ``tension_min``; the pretensions
    elsewhere (at a pose where they differ)."""
    case = Case.paper().at_pose(0.3, -0.3)
    for kind, s in systems().items():
        if s.max_tmds < 1:
            continue
        c = case.replace(model=kind)
        T = c.cables().pretension
        if "tension_min" in s.case_fields:
            assert not np.allclose(T, case.pretension)
        else:
            assert np.array_equal(T, np.asarray(case.pretension))
        assert ("inertia" in c.describe()["robot"]) == ("inertia" in s.case_fields)


def _cases() -> list[Case]:
    base = Case.paper().at_pose(0.2, -0.1).replace(air_damping=0.07, platform_mass=1.3)
    return [base, base.without_tmd(), base.with_tmds([TMD(0.03, 9.0, 0.1), TMD(0.02, 14.0, 0.2)])]


def test_parameter_vectors_are_built_by_name():
    """Every model's packed parameters carry, under each declared name, the case's
    value of that name (the order written once, in the declaration)."""
    for kind, s in systems().items():
        for c0 in _cases():
            if len(c0.tmds) > s.max_tmds:
                continue
            c = c0.replace(model=kind) if s.variant_of is None else c0
            if c.system is not s:
                continue
            p = dict(zip([q.name for q in s.params], s.pack(c).params, strict=True))
            assert p["m_e"] == c.platform_mass and p["b_r"] == c.air_damping
            assert p["inv_m_e"] == 1.0 / c.platform_mass
            for j, t in enumerate(c.tmds, start=1):
                key = "k_a" if "k_a" in p else f"k_a{j}"
                assert p[key] == t.stiffness
            s.check(tuple(p.values()))


def test_indices_and_vectors_name_their_parameters():
    params = get_system("nonlinear").params
    assert indices(params, "k_lin", "m_e") == (6, 0)
    with pytest.raises(KeyError, match="nope"):
        indices(params, "nope")
    values = {q.name: 1.0 for q in params}
    assert vector(params, values) == (1.0,) * len(params)
    with pytest.raises(KeyError, match="k_lin"):
        vector(params, {k: v for k, v in values.items() if k != "k_lin"})
    with pytest.raises(KeyError, match="extra"):
        vector(params, {**values, "extra": 2.0})


def test_the_stroke_of_a_point_platform_is_each_tmd_against_z1():
    rng = np.random.default_rng(3)
    case = Case.paper().with_tmds([TMD(), TMD(0.02, 10.0, 0.1), TMD(0.03, 12.0, 0.1)])
    s = case.system
    y = rng.normal(size=(50, len(s.states)))
    y[7, 4] = np.nan  # a sample not computed: left out
    got = tmd_strokes(case, y)
    z1 = y[:, 0]
    for j, name in enumerate(("z2", "z3", "z4")):
        d = np.abs(y[:, s.states.index(name)] - z1)
        assert got[j] == np.nanmax(d)
    one = Case.paper()
    assert tmd_strokes(one, {"z1": z1, "z2": y[:, 2]}) == [np.max(np.abs(y[:, 2] - z1))]
    assert math.isnan(tmd_strokes(one, {"z1": [np.nan], "z2": [0.0]})[0])


def test_the_stroke_on_the_rigid_body_is_against_the_tmds_point():
    """z_j - (z1 + (R r_j)_z), R from the quaternion (SciPy's rotation)."""
    tmds = [TMD(position=(0.05, 0.0)), TMD(0.02, 10.0, 0.1, position=(-0.03, 0.04))]
    case = Case.paper().replace(model="rigid_body").with_tmds(tmds)
    s = case.system
    rng = np.random.default_rng(5)
    y = np.zeros((20, len(s.states)))
    q = rng.normal(scale=0.1, size=(20, 3))
    y[:, [s.states.index(n) for n in ("qx", "qy", "qz")]] = q
    y[:, 0] = rng.normal(size=20) * 1e-2
    for name in ("z2", "z3"):
        y[:, s.states.index(name)] = rng.normal(size=20) * 1e-2
    R = Rotation.from_quat(np.column_stack([q, np.sqrt(1 - np.sum(q * q, axis=1))]))
    got = tmd_strokes(case, y)
    for j, (t, name) in enumerate(zip(tmds, ("z2", "z3"), strict=True)):
        zp = y[:, 0] + R.apply(np.array([*t.position, 0.0]))[:, 2]
        want = np.max(np.abs(y[:, s.states.index(name)] - zp))
        assert got[j] == pytest.approx(want, rel=1e-12)
        assert got[j] != pytest.approx(np.max(np.abs(y[:, s.states.index(name)] - y[:, 0])))


def test_one_warning_per_tmd_beyond_the_stroke_limit():
    case = Case.paper().with_tmds([TMD(), TMD(0.02, 10.0, 0.1), TMD(0.03, 12.0, 0.1)])
    big = 2.0 * STROKE_FRACTION_OF_FRAME * frame_span(case)
    w = validity_warnings(case, 1e-3, [0.0, big, math.nan])
    assert len(w) == 2
    assert w[0].startswith("TMD 2 stroke") and w[1].startswith("TMD 3 stroke")
    one = validity_warnings(Case.paper(), 1e-3, big)
    assert len(one) == 1 and one[0].startswith("TMD stroke max |z2 - z1|")
