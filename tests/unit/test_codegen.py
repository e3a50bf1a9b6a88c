"""The kernel generator (``cdpr_tmd.numerics.codegen``): the kernel modules kept in the
tree are exactly what the generator writes from the current model declarations, the
generated source is valid Python, and the source hash that marks a kernel as current
follows the model's source."""

from __future__ import annotations

import ast
import dataclasses
import importlib
import sys
import uuid
from pathlib import Path

import pytest

from cdpr_tmd.model.systems import get_system, systems
from cdpr_tmd.numerics.codegen import (
    GENERATED_DIR,
    LANE_WIDTHS,
    generate,
    module_name,
    source_hash,
    table_variants,
    write_generated,
)

SYSTEMS_DIR = Path(importlib.import_module("cdpr_tmd.model.systems").__file__).resolve().parent
BUILT_IN = {
    kind: s
    for kind, s in sorted(systems().items())
    if Path(importlib.import_module(s.module).__file__).resolve().parent == SYSTEMS_DIR
}
REGENERATE = (
    "run `python -m cdpr_tmd.numerics` (or `python -m cdpr_tmd.numerics.codegen`) to regenerate "
    "the kernels"
)


def test_the_built_in_models_are_found():
    assert {"nonlinear", "linear"} <= set(BUILT_IN)


@pytest.mark.parametrize("kind", sorted(BUILT_IN))
def test_kernel_in_the_tree_is_what_the_generator_writes(kind):
    s = BUILT_IN[kind]
    path = GENERATED_DIR / f"{module_name(s)}.py"
    assert path.is_file(), f"no kernel module {path} for model.kind {kind!r}: {REGENERATE}"
    assert generate(s) == path.read_text(encoding="utf-8"), (
        f"{path} is not what the generator writes from the current sources: {REGENERATE}"
    )


def test_no_kernel_module_without_its_model():
    files = {p.stem for p in GENERATED_DIR.glob("*.py") if p.stem != "__init__"}
    expected = {module_name(s) for s in BUILT_IN.values()}
    assert files == expected, (
        f"{GENERATED_DIR}: modules without a model {sorted(files - expected)}, models "
        f"without a module {sorted(expected - files)}: {REGENERATE}"
    )


@pytest.mark.slow
@pytest.mark.parametrize("kind", sorted(BUILT_IN))
def test_generated_source_compiles_and_provides_every_width(kind):
    s = BUILT_IN[kind]
    src = generate(s)
    assert generate(s) == src, "generation must be deterministic"
    compile(src, f"<kernel {kind}>", "exec")
    tree = ast.parse(src)
    funcs = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    for v in table_variants(s):
        assert f"run_c{v}" in funcs, f"the {kind} kernel has no run_c{v}"
    consts = {
        n.targets[0].id: ast.literal_eval(n.value)
        for n in tree.body
        if isinstance(n, ast.Assign) and isinstance(n.targets[0], ast.Name)
        and n.targets[0].id in ("SOURCE_SHA256", "LANE_WIDTHS", "N_STATES")
    }  # fmt: skip
    assert consts == {
        "SOURCE_SHA256": source_hash(s),
        "LANE_WIDTHS": tuple(LANE_WIDTHS),
        "N_STATES": s.n_states,
    }
    assert f"from {s.module} import {s.attr}" in src


def test_write_generated_writes_the_generated_text(tmp_path):
    s = get_system("linear")
    path = write_generated(s, tmp_path)
    assert path == tmp_path / f"{module_name(s)}.py"
    assert path.read_text(encoding="utf-8") == generate(s)
    mtime = path.stat().st_mtime_ns
    assert write_generated(s, tmp_path) == path
    assert path.stat().st_mtime_ns == mtime, "an up-to-date file must not be rewritten"
    assert not list(tmp_path.glob("*.partial"))


@pytest.fixture
def probe_module(tmp_path, monkeypatch):
    """A throw-away importable module ``(name, path)``."""
    name = f"cdpr_codegen_probe_{uuid.uuid4().hex}"
    path = tmp_path / f"{name}.py"
    path.write_text("X = 1\n", encoding="utf-8")
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.import_module(name)
    yield name, path
    sys.modules.pop(name, None)


def test_source_hash_follows_the_model_source(probe_module):
    name, path = probe_module
    system = dataclasses.replace(get_system("linear"), module=name, sources=())
    h1 = source_hash(system)
    assert len(h1) == 64 and int(h1, 16) >= 0
    assert source_hash(system) == h1
    path.write_text("X = 2\n", encoding="utf-8")
    h2 = source_hash(system)
    assert h2 != h1, "editing the model's module must change the kernel's source hash"
    path.write_text("X = 1\n", encoding="utf-8")
    assert source_hash(system) == h1


def test_source_hash_follows_the_extra_sources(probe_module):
    name, path = probe_module
    base = get_system("linear")
    alone = dataclasses.replace(base, sources=())
    with_probe = dataclasses.replace(base, sources=(name,))
    h = source_hash(with_probe)
    assert h != source_hash(alone)
    path.write_text("X = 3\n", encoding="utf-8")
    assert source_hash(with_probe) != h, "editing a listed source must change the hash"


def test_models_have_distinct_hashes():
    hashes = {kind: source_hash(s) for kind, s in BUILT_IN.items()}
    assert len(set(hashes.values())) == len(hashes)
