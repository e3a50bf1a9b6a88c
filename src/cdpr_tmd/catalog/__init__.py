"""The registry of studies: every module in this folder that defines ``STUDY`` (a
:class:`~cdpr_tmd.catalog.spec.Study`) is registered under ``Study.name``, as the
models are in :mod:`cdpr_tmd.model.systems`.  The CLI's study commands, ``reproduce``'s
sections beyond the paper, the results files' schemas, ``cdpr-tmd plot``, the report
sections and the simulation limits are loops over :func:`studies`.

Adding a study: ``docs/architecture.md`` ("Adding a study").
"""

from __future__ import annotations

import importlib
import pkgutil

from cdpr_tmd.catalog.spec import Cluster, Option, Resolved, RunContext, Study
from cdpr_tmd.studies.store import Schema, legacy_schema

_REGISTRY: dict[str, Study] = {}


def _discover() -> dict[str, Study]:
    if not _REGISTRY:
        found: dict[str, Study] = {}
        for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
            if info.name == "spec" or info.name.startswith("_"):
                continue
            mod = importlib.import_module(f"{__name__}.{info.name}")
            study = getattr(mod, "STUDY", None)
            if not isinstance(study, Study):
                continue
            if study.name in found:
                raise RuntimeError(f"two modules declare the study {study.name!r}")
            if legacy_schema(study.name) is not None:
                raise RuntimeError(f"study {study.name!r} is also in studies.store._SCHEMA")
            found[study.name] = study
        _REGISTRY.update(found)
    return _REGISTRY


def studies() -> dict[str, Study]:
    """Every registered study, by name, in name order."""
    return dict(_discover())


def get_study(name: str) -> Study:
    """The study called ``name``; ``KeyError`` naming the known ones."""
    reg = _discover()
    if name not in reg:
        raise KeyError(f"unknown study {name!r}; known: {sorted(reg)}")
    return reg[name]


def schema_for(name: str) -> Schema | None:
    """The results-file schema of study ``name``: a declared study's, else one of the
    studies :mod:`cdpr_tmd.studies.store` still knows itself, else None
    (:func:`cdpr_tmd.studies.store.open_results`'s ``schema_for``)."""
    reg = _discover()
    return reg[name].schema if name in reg else legacy_schema(name)


def figures_of(ds) -> dict:
    """Every figure of a results dataset (stem -> figure, unsaved): its declared
    study's (``Study.figures``), or :func:`~cdpr_tmd.output.plots.figures_for` for the
    studies not yet declared."""
    from cdpr_tmd.output.plots import figures_for

    reg = _discover()
    name = str(ds.attrs.get("study"))
    return reg[name].figures(ds) if name in reg else figures_for(ds)


def open_results(path, study: str | None = None):
    """:func:`cdpr_tmd.studies.store.open_results` knowing every study's schema: open,
    verify (checksum, provenance, the study's variables) and load a results file."""
    from cdpr_tmd.studies.store import open_results as _open

    return _open(path, study, schema_for=schema_for)


__all__ = [
    "Cluster",
    "Option",
    "Resolved",
    "RunContext",
    "Study",
    "figures_of",
    "get_study",
    "open_results",
    "schema_for",
    "studies",
]
