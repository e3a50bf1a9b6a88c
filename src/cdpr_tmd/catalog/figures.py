"""The ``figures`` study, declared (``STUDY``, at the end) with its workflow
(``cdpr-tmd figures``): the cable model's force curves (Figs. 6-7, ``model_curves.nc``)
and the free responses without and with the TMD (Figs. 11-12, ``responses.nc``).  It
runs itself (``Study.run``): two results files, written anew on every run (the model
curves need no simulation; the responses take a fraction of a second)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from cdpr_tmd._util import finite_or_none, utc_now
from cdpr_tmd.catalog.spec import Resolved, ResultsFile, RunContext, Study
from cdpr_tmd.config import case_from_config, config_to_toml
from cdpr_tmd.fileio import confined, remove_stale_partials, writable_folder
from cdpr_tmd.model.case import Case
from cdpr_tmd.output.plots import plot_model_curves, plot_responses, save_figures
from cdpr_tmd.output.report import fmt_opt, response_warnings
from cdpr_tmd.studies.distributed import DEFAULT_TIMEOUT, study_executor
from cdpr_tmd.studies.responses import (
    MODEL_CURVES_SCHEMA,
    RESPONSES_SCHEMA,
    model_curves,
    run_responses,
)
from cdpr_tmd.studies.store import write_dataset


@dataclass(frozen=True)
class FiguresSettings:
    """The ``figures`` study's inputs: the configured ``case`` and the configuration as
    TOML (``toml``, the results files' provenance)."""

    case: Case
    toml: str


def figures_settings(r: Resolved) -> FiguresSettings:
    """:class:`FiguresSettings` of a resolved configuration (nothing more to check)."""
    return FiguresSettings(r.case, r.toml)


def figures_study(
    cfg: dict | FiguresSettings,
    out_dir: str | Path,
    *,
    tmd: tuple[float, float] | None = None,
    extra: dict | None = None,
    executor=None,
    scheduler: str | None = None,
    security=None,
    scheduler_timeout: float = DEFAULT_TIMEOUT,
) -> dict:
    """Model curves (Figs. 6-7) and free responses (Figs. 11-12); files and figures.

    ``cfg``: :class:`FiguresSettings`, or a ``load_config`` tree (resolved here);
    ``tmd``: (m_a kg, k_a N/m) instead of the configured TMD's.

    With ``executor`` or ``scheduler`` (as in :func:`sweep_study`), each free response
    is one task on the cluster (the model curves need no simulation).
    """
    out_dir = Path(out_dir)
    if not isinstance(cfg, FiguresSettings):
        cfg = FiguresSettings(case_from_config(cfg), config_to_toml(cfg))
    case = cfg.case if tmd is None else cfg.case.with_tmd(*tmd)
    toml = cfg.toml
    writable_folder(out_dir)
    remove_stale_partials(out_dir)
    curves = model_curves(case, config_toml=toml, created=utc_now())
    cases: dict[str, Case] = {"no_tmd": case.without_tmd(), "tmd": case.with_tmd()}
    cases.update(extra or {})
    with study_executor(executor, scheduler, security=security, timeout=scheduler_timeout) as ex:
        resp = run_responses(cases, config_toml=toml, created=utc_now(), executor=ex)
    p1 = write_dataset(curves, confined(out_dir, "model_curves.nc"))
    p2 = write_dataset(resp, confined(out_dir, "responses.nc"))
    figs = save_figures(plot_model_curves(curves), out_dir) + save_figures(
        plot_responses(resp), out_dir
    )
    return {
        "files": [str(p1), str(p2)],
        "responses": {
            label: {
                "settling_time": finite_or_none(resp[f"settling_time_{label}"]),
                "peak": finite_or_none(resp[f"peak_{label}"]),
                "tmd_mass": resp.attrs[f"{label}_tmd_mass"]
                if resp.attrs[f"{label}_tmd_enabled"]
                else None,
                "tmd_stiffness": resp.attrs[f"{label}_tmd_stiffness"]
                if resp.attrs[f"{label}_tmd_enabled"]
                else None,
            }
            for label in cases
        },
        "warnings": response_warnings(resp, cases),
        "figures": [str(p) for p in figs],
    }


# -- the declaration -------------------------------------------------------------------
def _run(st: FiguresSettings, ctx: RunContext) -> dict:
    c = ctx.cluster
    return figures_study(st, ctx.out_dir, executor=c.executor, scheduler=c.scheduler,
                         security=c.security, scheduler_timeout=c.timeout)  # fmt: skip


def _report(s: dict) -> list[tuple]:
    """The free responses' settling times and peaks."""
    rows = [[label, fmt_opt(r["settling_time"]), fmt_opt(r["peak"])]
            for label, r in s["responses"].items()]  # fmt: skip
    return [
        ("h2", "Model curves and free responses"),
        ("p", "The cable's spring and damper forces (Figs. 6-7) and the free responses "
              "after the configured excitation, without and with the TMD (Figs. 11-12)."),
        ("table", ["Response", "settling time (s)", "peak (m)"], rows),
    ]  # fmt: skip


STUDY = Study(
    name="figures",
    title="cdpr-tmd figures: the model curves and the free responses",
    help="model figures (Figs. 6-7) and free responses (11-12)",
    docs="docs/guide.md",
    report=_report,
    lines=lambda s: s["files"] + s["figures"],
    settings=figures_settings,
    run=_run,
    files=(
        ResultsFile("model_curves", MODEL_CURVES_SCHEMA, plot_model_curves),
        ResultsFile("responses", RESPONSES_SCHEMA, plot_responses),
    ),
    in_reproduce=False,
)
