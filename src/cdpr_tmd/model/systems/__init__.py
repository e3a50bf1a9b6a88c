"""The registry of models: every module in this folder that defines ``SYSTEM`` (a
:class:`~cdpr_tmd.model.systems.spec.System`), or a tuple ``SYSTEMS`` of them, is
registered under each ``System.kind``, the ``model.kind`` configuration value that
selects it."""

from __future__ import annotations

import importlib
import pkgutil

from cdpr_tmd.model.systems.spec import Packed, Param, System

_REGISTRY: dict[str, System] = {}


def _discover() -> dict[str, System]:
    if not _REGISTRY:
        for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
            if info.name == "spec" or info.name.startswith("_"):
                continue
            mod = importlib.import_module(f"{__name__}.{info.name}")
            declared = getattr(mod, "SYSTEMS", None) or (getattr(mod, "SYSTEM", None),)
            for system in declared:
                if not isinstance(system, System):
                    continue
                if getattr(mod, system.attr, None) is not system:
                    raise RuntimeError(f"{mod.__name__}.{system.attr} is not {system.kind!r}")
                if system.kind in _REGISTRY:
                    raise RuntimeError(f"two systems declare model.kind {system.kind!r}")
                _REGISTRY[system.kind] = system
    return _REGISTRY


def systems() -> dict[str, System]:
    """Every registered system, by ``model.kind``."""
    return dict(_discover())


def get_system(kind: str) -> System:
    """The system for ``model.kind``; ``KeyError`` naming the known kinds."""
    reg = _discover()
    if kind not in reg:
        raise KeyError(f"unknown model.kind {kind!r}; known: {sorted(reg)}")
    return reg[kind]


__all__ = ["Packed", "Param", "System", "get_system", "systems"]
