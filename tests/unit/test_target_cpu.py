"""The CPU the kernels are compiled for (``codegen.target_cpu``) and the lane count
chosen for it (``codegen.default_lanes``, the engine's ``DEFAULT_LANES``)."""

from __future__ import annotations

import pytest
from numba.core import config

from cdpr_tmd.numerics import engine
from cdpr_tmd.numerics.codegen import MAX_LANES, TargetCPU, default_lanes, target_cpu


@pytest.mark.parametrize(
    ("features", "isa", "doubles", "lanes"),
    [
        ("+sse2,+avx,+avx2,+fma,+avx512f,+avx512vl", "AVX-512", 4, 8),
        ("+sse2,+avx,+avx2,+fma,-avx512f,-avx512vl", "AVX2", 4, 8),
        ("+sse2,+avx,-avx2", "AVX", 4, 8),
        ("+sse2,+sse4.2,-avx,-avx2", "SSE2", 2, 4),
        ("+neon", "NEON", 2, 4),
        ("-sse2", "none", 1, 2),
    ],
)
def test_target_follows_numbas_cpu_settings(monkeypatch, features, isa, doubles, lanes):
    # NUMBA_CPU_NAME / NUMBA_CPU_FEATURES (numba.core.config) override the host's.
    monkeypatch.setattr(config, "CPU_NAME", "some-cpu")
    monkeypatch.setattr(config, "CPU_FEATURES", features)
    t = target_cpu()
    assert t == TargetCPU("some-cpu", isa, doubles)
    assert default_lanes(t) == lanes


def test_host_target_and_the_engines_default_lanes():
    t = target_cpu()
    assert t.name and t.doubles in (1, 2, 4)
    assert 1 <= default_lanes(t) <= MAX_LANES
    # The engine's default is the one chosen for the CPU found when it was imported.
    assert engine.DEFAULT_LANES == default_lanes()
