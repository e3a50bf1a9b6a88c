"""The table sizes a model's kernel is written for (``System.table_sizes``): checked in
the declaration, the generated module has exactly those variants, the engine runs the
smallest declared size that holds a batch's widest row, and a merged one-entry table
run padded on the four-entry kernel gives bit-identical results to its own variant."""

from __future__ import annotations

import ast
import dataclasses

import numpy as np
import pytest

from cdpr_tmd import Case
from cdpr_tmd.model.systems import get_system, systems
from cdpr_tmd.numerics import engine
from cdpr_tmd.numerics.codegen import GENERATED_DIR, module_name, table_variants
from cdpr_tmd.numerics.engine import pack, run_packed, table_variant


@pytest.mark.parametrize("bad", [(), (4, 1), (1, 1), (0, 4), (1.0, 4), (True, 4)])
def test_a_bad_declaration_names_table_sizes(bad):
    with pytest.raises(ValueError, match="table_sizes"):
        dataclasses.replace(get_system("nonlinear"), table_sizes=bad)


def _functions(kind: str) -> set[str]:
    path = GENERATED_DIR / f"{module_name(get_system(kind))}.py"
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}


@pytest.mark.parametrize("kind", sorted(systems()))
def test_the_generated_module_has_exactly_the_declared_variants(kind):
    s = get_system(kind)
    funcs = _functions(kind)
    runs = {f for f in funcs if f.startswith("run_c")}
    sizes = table_variants(s)
    want = {f"run_c{n}" for n in sizes}
    if s.base_states and s.entry_force is not None:
        want |= {f"run_c{n}b" for n in sizes}
    assert runs == want
    if s.entry_force is not None:
        assert sizes == tuple(s.table_sizes)


def test_the_paper_model_keeps_its_one_entry_variant_and_the_others_do_not():
    assert table_variants(get_system("nonlinear")) == (1, 4, 8, 16)
    assert table_variants(get_system("linear")) == (1,)
    for kind in ("nonlinear_em", "nonlinear_2tmd", "rigid_body", "translational_3dof"):
        assert 1 not in table_variants(get_system(kind)), kind


@pytest.mark.parametrize(
    ("kind", "entries", "variant"),
    [("nonlinear", 1, 1), ("nonlinear", 2, 4), ("nonlinear", 5, 8), ("nonlinear", 16, 16),
     ("nonlinear_em", 1, 4), ("nonlinear_semi_active", 3, 4), ("nonlinear_2tmd", 9, 16),
     ("linear", 1, 1)],
)  # fmt: skip
def test_the_engine_runs_the_smallest_declared_size_that_holds_the_row(kind, entries, variant):
    nf = len(get_system(kind).table_fields)
    assert table_variant(kind, np.zeros((3, nf * entries))) == variant


def test_a_row_wider_than_every_declared_size_is_refused_naming_the_largest():
    with pytest.raises(ValueError, match=r"\(1\)"):
        table_variant("linear", np.zeros((1, 2)))


def test_a_centred_batch_of_another_model_runs_on_its_four_entry_kernel():
    batch = pack([Case.paper().replace(model="nonlinear_em")])
    assert batch.table.shape[1] == len(get_system("nonlinear_em").table_fields)  # merged
    assert table_variant(batch.kind, batch.table) == 4


@pytest.mark.slow  # compiles nonlinear.run_c4
def test_a_merged_table_padded_onto_c4_is_bit_identical_to_its_own_variant(monkeypatch):
    base = Case.paper()
    cases = [base.with_tmd(mass=m, stiffness=k) for m in (0.05, 0.1) for k in (2.0, 9.0)]
    cases += [base.without_tmd(), base.replace(excitation=base.excitation)]
    batch = pack(cases)
    assert table_variant(batch.kind, batch.table) == 1
    merged, yend1 = run_packed(batch, 8, final_state=True)
    real = engine.table_variant
    monkeypatch.setattr(engine, "table_variant", lambda kind, table: max(4, real(kind, table)))
    padded, yend4 = run_packed(batch, 8, final_state=True)
    assert np.array_equal(merged, padded, equal_nan=True)
    assert np.array_equal(yend1, yend4)
