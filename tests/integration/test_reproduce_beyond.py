"""``reproduce`` runs the studies beyond the paper (electromagnetic TMD, 3-DOF platform,
pretension, ..., adaptive, friction) into its folder on reduced grids: the report's section "Models beyond the
paper" carries their numbers as their results files hold them, and the same section
as their own Markdown files; a second run reuses their files; bad input to them stops
reproduce before any work (``--paper-only`` is in test_studies.py's reproduce test)."""

from __future__ import annotations

import contextlib
import io
import json

import pytest

from cdpr_tmd.catalog import open_results
from cdpr_tmd.catalog.pretension import rows as pretension_rows
from cdpr_tmd.cli.main import main
from cdpr_tmd.studies.electromagnetic import em_optimum
from cdpr_tmd.studies.platform3dof import platform3dof_summary
from small_grids import SMALL_SWEEP, SMALL_WS

#: The paper's part as in test_studies.py, the amplitude and optimiser sections shrunk,
#: and the three studies on the grids their own tests use.
SMALL = [
    *SMALL_SWEEP, "sweep.extended_stiffness_max=26", *SMALL_WS,
    "amplitude.n_impulses=3", "amplitude.backbone_points=4", "amplitude.backbone_periods=4",
    "amplitude.stiffness_min=14", "amplitude.stiffness_max=22", "amplitude.stiffness_step=1",
    "amplitude.n_dampings=2",
    "optimize.popsize=4", "optimize.generations=2", "optimize.polish_rounds=1",
    "optimize.polish_points=3", "optimize.candidates=3", "optimize.nx=2", "optimize.ny=2",
    "electromagnetic.n_load_resistances=5",
    "pretension.min=20", "pretension.max=200", "pretension.n=3",
    "pretension.search_points=3", "pretension.search_rounds=2",
    "platform3dof.n_samples=1501", "platform3dof.nx=3", "platform3dof.ny=3",
    "rigidbody.nx=2", "rigidbody.ny=2", "rigidbody.t_max=40",
    "uncertainty.samples=64",
    "adaptive.nx=2", "adaptive.ny=2", "adaptive.global_points=0", "adaptive.points=2",
    "adaptive.rounds=1",
    "friction.forces=[0.0, 0.3]", "friction.impulses=[0.1]", "friction.friction_velocity=0.001",
    "loads.random_duration=3", "loads.frf_levels=0.02", "frequency.harmonics=1",
    "frequency.frequency_start=2.0", "frequency.frequency_end=3.5", "loads.frf_step=0.2",
]  # fmt: skip
STUDIES = ("adaptive", "electromagnetic", "friction", "loads", "platform3dof", "pretension",
           "rigidbody", "tmds", "uncertainty")  # fmt: skip
HEADINGS = {
    "adaptive": "### Pose-scheduled TMDs: retuned at every pose",
    "friction": "### Friction in the TMD's guide",
    "electromagnetic": "### Electromagnetic TMD: settling time and harvested energy",
    "loads": "### Loads beyond the impulse",
    "platform3dof": "### The 3-DOF translational platform against the 1-DOF model",
    "pretension": "### Cable pretension against a TMD",
    "rigidbody": "### The platform as a rigid body against the 1-DOF model",
    "tmds": "### Several TMDs: one TMD against two of the same total mass",
    "uncertainty": "### The design under uncertainty",
}


def _sets(items: list[str]) -> list[str]:
    return sum((["--set", s] for s in items), [])


@pytest.fixture(scope="module")
def times_file(tmp_path_factory):
    """This module's file of study times (workflows.history)."""
    return tmp_path_factory.mktemp("user_cache") / "study_times.json"


@pytest.fixture(scope="module")
def run(tmp_path_factory, times_file):
    """The output folder of the first reproduce (its study times in ``times_file``)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("CDPR_TMD_STUDY_TIMES", str(times_file))
        yield tmp_path_factory.mktemp("reproduce")


@pytest.fixture(scope="module")
def first(run):
    """The first reproduce into ``run``: its summary, report texts and study-file mtimes."""
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["reproduce", "--out", str(run), "--json", "--quiet", *_sets(SMALL)]) == 0
    return {
        "summary": json.loads(buf.getvalue()),
        "md": (run / "report.md").read_text(encoding="utf-8"),
        "html": (run / "report.html").read_text(encoding="utf-8"),
        "mtimes": {s: (run / f"{s}.nc").stat().st_mtime_ns for s in STUDIES},
    }


def _section(md: str, study: str) -> str:
    """The report's subsection of ``study`` (to the next heading of its level or up)."""
    start = md.index(HEADINGS[study])
    ends = [i for i in (md.find("\n### ", start + 1), md.find("\n## ", start + 1)) if i > 0]
    return md[start : min(ends) if ends else len(md)]


@pytest.mark.slow
def test_the_report_has_one_subsection_per_study(run, first):
    md, html, s = first["md"], first["html"], first["summary"]
    assert md.count("## Models beyond the paper") == 1
    assert md.index("## Models beyond the paper") > md.index("## Figures")
    assert set(s["beyond"]) == set(STUDIES)
    for study, doc in (("adaptive", "docs/adaptive.md"),
                       ("friction", "docs/friction.md"),
                       ("electromagnetic", "docs/electromagnetic.md"),
                       ("loads", "docs/loads.md"),
                       ("platform3dof", "docs/platform_3dof.md"),
                       ("pretension", "docs/pretension.md"),
                       ("rigidbody", "docs/rigid_body.md"),
                       ("tmds", "docs/several_tmds.md"),
                       ("uncertainty", "docs/uncertainty.md")):  # fmt: skip
        sec = _section(md, study)
        assert doc in sec
        assert s["beyond"][study]["n_computed"] == s["beyond"][study]["n_simulations"] > 0
        # its figures, linked by name beside the report and embedded in the HTML
        pngs = [f for f in s["beyond"][study]["figures"] if f.endswith(".png")]
        assert pngs
        for f in pngs:
            name = f.rsplit("/", 1)[-1]
            assert f"]({name})" in sec
            assert (run / name).is_file()
    assert "Electromagnetic TMD: settling time and harvested energy" in html
    # the rigid-body section says where the 1-DOF model holds, and counts what it cannot
    # certify (status 1) rather than hiding it
    rb = _section(md, "rigidbody")
    assert "Where the paper's 1-DOF model holds" in rb and "not certified" in rb
    figures = s["figure_files"] + sum((b["figures"] for b in s["beyond"].values()), [])
    assert html.count("data:image/png;base64,") == sum(f.endswith(".png") for f in figures)


@pytest.mark.slow
def test_the_numbers_are_those_of_the_results_files(run, first):
    md = first["md"]
    # Electromagnetic: the optima per friction.
    em = em_optimum(open_results(run / "electromagnetic.nc", "electromagnetic"))
    sec = _section(md, "electromagnetic")
    assert f"No TMD: {em['settling_time_no_tmd']:.4g} s" in sec
    assert f"R_l = {em['den_hartog_load_resistance']:.4g} ohm" in sec
    for c in em["curves"]:
        for key in ("optimum_settling_time", "best_harvested_energy", "settling_time_den_hartog",
                    "harvested_energy", "optimum_load_resistance"):  # fmt: skip
            assert f"| {c[key]:.4g} " in sec, key
    assert em["curves"] == first["summary"]["beyond"]["electromagnetic"]["curves"]
    # 3-DOF: the largest in-plane motion and settling-time difference, without / with.
    st = platform3dof_summary(open_results(run / "platform3dof.nc", "platform3dof"))
    sec = _section(md, "platform3dof")
    for tl in ("no_tmd", "tmd"):
        for var in ("inplane_x", "difference", "difference_inplane"):
            r = st[tl][var]
            assert f"{r['value']:.4g} " in sec and f"mean {r['mean']:.4g}" in sec, (tl, var)
    # Pretension: every row's settling times and the re-optimised TMD.
    rows = pretension_rows(open_results(run / "pretension.nc", "pretension"))
    sec = _section(md, "pretension")
    for r in rows:
        cells = [r["pretension"], r["settling_time_no_tmd"], r["settling_time_tmd"],
                 r["optimum_stiffness"], r["peak_tension_no_tmd"]]  # fmt: skip
        line = next(li for li in sec.splitlines() if li.startswith(f"| {r['pretension']:.4g} |"))
        for v in cells:
            assert f"| {v:.4g} |" in line, (r["pretension"], v)
    # Loads: every design's row of its file's numbers.
    from cdpr_tmd.catalog.loads import DESIGN_NAMES, summary_from_dataset

    lo = summary_from_dataset(open_results(run / "loads.nc", "loads"))
    assert lo["designs"] == first["summary"]["beyond"]["loads"]["designs"]
    sec = _section(md, "loads")
    for name, d in lo["designs"].items():
        line = next(li for li in sec.splitlines() if li.startswith(f"| {DESIGN_NAMES[name]} |"))
        for v in (d["residual_settling_time"], 1e3 * d["rms_z1"], 1e3 * d["peak_frf"][0],
                  d["transmissibility_peak"]):  # fmt: skip
            assert f"| {v:.4g} |" in line, (name, v)


@pytest.mark.slow
def test_the_several_tmds_numbers_are_those_of_its_file(run, first):
    from cdpr_tmd.studies.several_tmds import design_summary

    d = design_summary(open_results(run / "tmds.nc", "tmds"))
    assert d["designs"] == first["summary"]["beyond"]["tmds"]["designs"]
    sec = _section(first["md"], "tmds")
    for name, r in d["designs"].items():
        assert f"| {r['mean']:.4g} |" in sec, name
        assert f"{r['worst']:.4g} at ({r['worst_at'][0]:g}, {r['worst_at'][1]:g})" in sec


@pytest.mark.slow
def test_each_study_writes_the_same_section_to_its_own_markdown(run, first):
    for study in STUDIES:
        own = (run / f"{study}.md").read_text(encoding="utf-8")
        assert own.startswith("# cdpr-tmd: ")
        title, blank, body = own.split("\n", 2)  # the report nests the section one level
        assert blank == "" and body.startswith("## ")
        assert ("#" + body).strip() == _section(first["md"], study).strip(), study


def _recorded(summary: dict) -> dict | None:
    from cdpr_tmd.workflows import history

    return history.load_times(history.history_key(summary["config_hash"]))


@pytest.mark.slow
def test_a_warm_run_records_its_study_times_and_a_cold_one_does_not(
    run, first, times_file, monkeypatch
):
    from cdpr_tmd.workflows.history import WARM_COMPILE_S

    monkeypatch.setenv("CDPR_TMD_STUDY_TIMES", str(times_file))
    s = first["summary"]
    got = _recorded(s)
    if s["compile_s"] <= WARM_COMPILE_S:
        assert got == {n: s["beyond"][n]["elapsed_s"] for n in STUDIES}
    else:  # this run compiled kernels: its times would mislead the next run's order
        assert got is None


@pytest.mark.slow
def test_a_second_reproduce_reuses_the_study_files(run, first, capsys, times_file, monkeypatch):
    monkeypatch.setenv("CDPR_TMD_STUDY_TIMES", str(times_file))
    assert main(["reproduce", "--out", str(run), "--json", "--quiet", *_sets(SMALL)]) == 0
    s = json.loads(capsys.readouterr().out)
    for study in STUDIES:
        assert s["beyond"][study]["n_computed"] == 0
        assert (run / f"{study}.nc").stat().st_mtime_ns == first["mtimes"][study]
    assert _recorded(s) == _recorded(first["summary"])  # reused studies: nothing measured
    md = (run / "report.md").read_text(encoding="utf-8")
    assert "| electromagnetic | electromagnetic.nc | 13 | 0 |" in md
    # The numbers are unchanged.
    for study in STUDIES:
        assert _section(md, study) == _section(first["md"], study)


def test_bad_input_to_a_study_stops_reproduce_before_any_work(tmp_path, capsys):
    # 200 x 200 poses of the 3-DOF study: its 8 per pose are above limits.max_simulations
    # (lowered here); refused before the sweep runs.
    out = tmp_path / "r"
    rc = main(["reproduce", "--out", str(out), "--quiet",
               *_sets(["platform3dof.nx=200", "platform3dof.ny=200",
                       "limits.max_simulations=200000"])])  # fmt: skip
    err = capsys.readouterr().err
    assert rc == 2 and "platform3dof.nx/platform3dof.ny" in err and "platform3dof study" in err
    assert "--paper-only skips it" in err
    assert "Traceback" not in err
    assert not out.exists()


def test_a_study_that_does_not_apply_is_skipped_and_said_why():
    from cdpr_tmd.config import load_config
    from cdpr_tmd.output.report import markdown
    from cdpr_tmd.workflows.beyond import beyond, beyond_blocks, check_beyond, not_applicable

    assert not_applicable(load_config()) == {}
    em = not_applicable(load_config(overrides=["tmd.kind=electromagnetic"]))
    assert set(em) == {"loads", "platform3dof", "rigidbody", "tmds"}
    two = not_applicable(load_config(overrides=["tmd.2.mass=0.02"]))
    assert set(two) == {
        "adaptive",
        "electromagnetic",
        "friction",
        "loads",
        "platform3dof",
        "pretension",
    }
    check_beyond(load_config(overrides=["tmd.2.mass=0.02"]))  # the skipped ones unchecked
    md = markdown(beyond_blocks({name: {"skipped": why} for name, why in two.items()}))
    for name, why in two.items():
        assert f"`cdpr-tmd {name}`: skipped" in md and why in md
    assert set(beyond()) == set(STUDIES)
