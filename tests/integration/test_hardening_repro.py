"""Issue 15, classes 7 and 11: ``reproduce`` and its study keys, a folder holding files of
another configuration, the report's timing, the README's example files."""

from __future__ import annotations

import contextlib
import io
import json
import re
import shlex
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from test_reproduce_beyond import SMALL, _sets

from cdpr_tmd.cli.main import main
from cdpr_tmd.config import load_config
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.workflows.beyond import beyond, reproduce_config, sections


def _help(argv: list[str]) -> str:
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), pytest.raises(SystemExit):
        main(argv)
    return " ".join(buf.getvalue().split())  # argparse wraps lines


def test_reproduce_help_names_every_study_beyond_the_paper():
    text = _help(["reproduce", "--help"])
    for study in beyond():
        assert study in text, study
    assert "tmds" in _help(["--help"])


@pytest.mark.parametrize(
    ("item", "study"),
    [("pretension.n=0", "pretension"), ("electromagnetic.n_load_resistances=0", "electromagnetic"),
     ("platform3dof.n_samples=1", "platform3dof"), ("tmds.total_mass=-1", "tmds"),
     ("rigidbody.nx=0", "rigidbody"), ("rigidbody.t_max=0", "rigidbody")],
)  # fmt: skip
def test_a_bad_key_of_a_study_beyond_the_paper_says_paper_only_skips_it(tmp_path, capsys,
                                                                       item, study):  # fmt: skip
    out = tmp_path / "r"
    assert main(["reproduce", "--out", str(out), "--quiet", "--set", item]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert item.split("=")[0] in err and "must be" in err
    assert f"in the {study} study" in err and "--paper-only skips it" in err
    assert not out.exists()


def test_a_bad_key_in_the_file_gets_the_hint_too(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text("[tmds]\ntotal_mass = -1.0\n", encoding="utf-8")
    with pytest.raises(ConfigError) as exc:
        reproduce_config(f, [])
    assert exc.value.key == "tmds.total_mass" and "--paper-only" in str(exc.value)


def test_paper_only_does_not_check_the_studies_it_skips(tmp_path, capsys):
    f = tmp_path / "c.toml"
    f.write_text("[pretension]\nn = 0\n[tmd]\nmass = 0.06\n", encoding="utf-8")
    cfg = reproduce_config(f, ["electromagnetic.n_load_resistances=-3"], paper_only=True)
    assert cfg["tmd"]["mass"] == 0.06  # the paper's keys are read
    assert cfg["pretension"] == load_config()["pretension"]  # built-in values
    assert "not read" in capsys.readouterr().err
    # Valid keys of the skipped studies are kept (the results files' keys do not change).
    assert reproduce_config(None, ["pretension.n=5"], paper_only=True) == load_config(
        None, ["pretension.n=5"]
    )
    # A bad key of the paper's study is still refused.
    with pytest.raises(ConfigError, match="tmd.mass"):
        reproduce_config(None, ["tmd.mass=-1", "pretension.n=0"], paper_only=True)
    assert set(sections()) == set(beyond())


def test_the_report_says_when_its_time_includes_compilation():
    from cdpr_tmd.output.report import timing_sentence

    assert "including 12.5 s of compiling" in timing_sentence(
        {"elapsed_s": 30.0, "compile_s": 12.5}
    )
    assert "no compilation" in timing_sentence({"elapsed_s": 30.0, "compile_s": 0.0})


def test_compile_timer_measures_a_compilation():
    import numba

    from cdpr_tmd.workflows.paper import compile_timer

    @numba.njit(cache=False)
    def f(x):
        return x + 1

    with compile_timer() as compiling:
        assert compiling() == 0.0
        f(1.0)
        assert compiling() > 0.0
        t = compiling()
        f(2.0)  # already compiled: no more time
        assert compiling() == t


@pytest.mark.slow
def test_paper_only_into_a_folder_of_another_configuration(tmp_path, capsys):
    """A folder with a study's files of another configuration (as after ``reproduce
    calibrated.toml``), then ``reproduce --paper-only`` into it: the report lists those
    files, takes nothing from them, and they are left untouched; a bad key of a skipped
    study is not checked."""
    out = tmp_path / "r"
    em = ["electromagnetic.n_load_resistances=3", "tmd.damping=0.3"]
    assert main(["electromagnetic", "--out", str(out), "--quiet", *_sets(SMALL + em)]) == 0
    theirs = {p.name: p.read_bytes() for p in out.iterdir()}
    assert {"electromagnetic.nc", "electromagnetic.md", "em_settling_time.png"} <= set(theirs)
    capsys.readouterr()
    argv = ["reproduce", "--paper-only", "--out", str(out), "--quiet", "--json"]
    assert main([*argv, *_sets(SMALL + ["pretension.n=0"])]) == 0
    cap = capsys.readouterr()
    s = json.loads(cap.out)
    assert "electromagnetic.nc" in cap.err and "another configuration" in cap.err
    for name, data in theirs.items():  # nothing of theirs replaced or removed
        assert (out / name).read_bytes() == data, name
    (other,) = s["other_configuration"]  # only that study's file, not this run's own
    assert other["file"] == "electromagnetic.nc" and other["study"] == "electromagnetic"
    assert other["config_hash"] != s["config_hash"]
    assert set(other["companions"]) == set(theirs) - {"electromagnetic.nc"}
    md = (out / "report.md").read_text(encoding="utf-8")
    sec = md[md.index("## Files of another configuration") : md.index("## Paper vs. this run")]
    for name in theirs:
        assert f"`{name}`" in sec, name
    assert s["config_hash"] in sec and other["config_hash"] in sec
    assert "### Electromagnetic TMD" not in md  # nothing of theirs in the report
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "Files of another configuration" in html
    assert "Whole study:" in md and ("compiling" in md or "no compilation" in md)


#: Grid size key -> (its extent's smallest and largest key, two values for them).
GRID_SIZES = {
    "workspace.nx": ("workspace.x_min", "workspace.x_max", 0.0, 0.3),
    "workspace.ny": ("workspace.y_min", "workspace.y_max", -0.3, 0.0),
    "optimize.nx": ("workspace.x_min", "workspace.x_max", 0.0, 0.3),
    "linear.n_mass_ratios": ("linear.mass_ratio_min", "linear.mass_ratio_max", 0.02, 0.1),
    "pretension.n": ("pretension.min", "pretension.max", 20.0, 200.0),
    "amplitude.n_impulses": ("amplitude.impulse_min", "amplitude.impulse_max", 0.5, 2.0),
    "amplitude.n_dampings": ("amplitude.damping_min", "amplitude.damping_max", 0.1, 1.0),
    "electromagnetic.n_load_resistances": (
        "electromagnetic.load_resistance_min", "electromagnetic.load_resistance_max", 1.0, 9.0),
}  # fmt: skip


@pytest.mark.parametrize("key", sorted(GRID_SIZES))
def test_a_grid_size_of_one_is_allowed_only_with_min_equal_to_max(key):
    """The key table documents it (docs/parameters.md, paper.toml) and it is checked by
    the study whose grid it is (its settings, or its ``check``), before any work."""
    from cdpr_tmd.catalog import studies
    from cdpr_tmd.config.keys import KEYS
    from cdpr_tmd.config.loader import load_config
    from cdpr_tmd.workflows.driver import prepare

    section = key.split(".")[0]
    declared = studies().get(section)

    def check(items):
        cfg = load_config(None, items)
        if declared is not None:
            prepare(declared, cfg)

    lo_key, hi_key, lo, hi = GRID_SIZES[key]
    assert KEYS[key].lo == 1 and "1 only when" in KEYS[key].doc
    with pytest.raises(ConfigError) as exc:
        check([f"{key}=1", f"{lo_key}={lo}", f"{hi_key}={hi}"])
    assert exc.value.key == key and "must be >= 2" in exc.value.message
    check([f"{key}=1", f"{lo_key}={lo}", f"{hi_key}={lo}"])  # a point: allowed


# --- figures ----------------------------------------------------------------------------


def _colorbar_labels(fig) -> list[list[str]]:
    """Each colour bar's tick labels (major and minor, the drawn ones), after drawing."""
    fig.canvas.draw()
    out = []
    for ax in fig.axes:
        cb = getattr(ax, "_colorbar", None)
        if cb is not None:
            axis = ax.yaxis if cb.orientation == "vertical" else ax.xaxis
            lo, hi = cb.vmin, cb.vmax
            out.append([t.get_text() for t in axis.get_ticklabels(which="both")
                        if t.get_text() and lo <= t.get_position()[1] <= hi])  # fmt: skip
    return out


def _close(figs):
    import matplotlib.pyplot as plt

    for f in figs.values():
        plt.close(f)


@pytest.mark.slow
def test_log_colour_bars_label_their_ticks_as_plain_numbers():

    from test_figures_robust import _sweep_ds

    from cdpr_tmd.catalog import figures_of

    ts = np.array([[5.0, 6.0, 8.0, 12.0], [14.0, 18.0, 22.0, 30.0], [9.0, 7.0, 6.5, 25.0]])
    figs = figures_of(_sweep_ds(ts))
    try:
        (labels,) = _colorbar_labels(figs["fig10_sweep_heatmap"])
    finally:
        _close(figs)
    assert labels and all(re.fullmatch(r"\d+(\.\d+)?", s) for s in labels), labels
    assert {"6", "10", "20"} <= set(labels), labels


def _several_tmds_ds(ts) -> xr.Dataset:
    ts = np.asarray(ts, dtype=float)
    designs = ["one_den_hartog", "two_den_hartog", "one_robust", "two_robust"]
    return xr.Dataset(
        {"settling_time": (("design", "y", "x"), ts)},
        coords={"design": designs[: ts.shape[0]], "x": np.linspace(0.0, 0.3, ts.shape[2]),
                "y": np.linspace(-0.3, 0.0, ts.shape[1])},
        attrs={"study": "tmds", "pose_x": 0.0, "pose_y": 0.0, "corner_x": 0.3,
               "corner_y": -0.3, "total_mass": 0.057},
    )  # fmt: skip


@pytest.mark.slow
def test_the_several_tmds_figure_shares_one_colour_scale_and_legends_only_where_they_apply():
    from cdpr_tmd.catalog.tmds import figures as plot_several_tmds

    rng = np.random.default_rng(3)
    ts = np.stack([rng.uniform(a, b, (3, 3)) for a, b in ((4, 12), (3, 6), (3, 5), (2.5, 4))])
    ts[3, 0, 0] = np.nan  # one unsettled cell in the last panel
    figs = plot_several_tmds(_several_tmds_ds(ts))
    fig = figs["several_tmds"]
    try:
        fig.canvas.draw()
        panels = [ax for ax in fig.axes if getattr(ax, "_colorbar", None) is None]
        bars = [ax._colorbar for ax in fig.axes if getattr(ax, "_colorbar", None) is not None]
        assert len(panels) == 4 and len(bars) == 1  # one colour bar for every panel
        (bar,) = bars
        assert bar.vmin == pytest.approx(np.nanmin(ts)) and bar.vmax == pytest.approx(
            np.nanmax(ts)
        )
        for ax in panels:  # every map on that one scale
            (mesh,) = ax.collections[:1]
            assert (mesh.norm.vmin, mesh.norm.vmax) == pytest.approx(
                (bar.vmin, bar.vmax), rel=1e-12
            )
        texts = [[t.get_text() for t in ax.get_legend().get_texts()] if ax.get_legend() else []
                 for ax in panels]  # fmt: skip
    finally:
        _close(figs)
    assert texts[0] == ["Den Hartog tuning pose"]
    assert texts[1] == ["Den Hartog tuning poses"]
    assert texts[2] == []  # a robust design: no tuning pose, nothing hatched, no legend
    assert texts[3] == ["not settled (1)"]


@pytest.mark.slow
def test_the_electromagnetic_legends_give_their_units():
    from cdpr_tmd.catalog.electromagnetic import figures as plot_electromagnetic

    rl = np.geomspace(1.0, 100.0, 5)
    ts = np.array([[9.0, 5.0, 4.0, 6.0, 8.0], [10.0, 6.0, 5.0, 7.0, 9.0]])
    ds = xr.Dataset(
        {"settling_time": (("friction", "load_resistance"), ts),
         "status": (("friction", "load_resistance"), np.zeros(ts.shape, dtype=np.int32)),
         "harvested_energy": (("friction", "load_resistance"), ts * 1e-3),
         "settling_time_no_tmd": ((), 160.0)},
        coords={"friction": [0.0, 0.01], "load_resistance": rl},
        attrs={"study": "electromagnetic", "den_hartog_load_resistance": 10.0},
    )  # fmt: skip
    figs = plot_electromagnetic(ds)
    try:
        texts = {k: [t.get_text() for t in f.axes[0].get_legend().get_texts()]
                 for k, f in figs.items()}  # fmt: skip
    finally:
        _close(figs)
    optima = [t for t in texts["em_harvested_energy"] if t.startswith("optimum")]
    assert len(optima) == 2 and all(t.endswith(" J") for t in optima), optima
    optima = [t for t in texts["em_settling_time"] if t.startswith("optimum")]
    assert len(optima) == 2 and all(t.endswith(" s") for t in optima), optima


# --- the README's example files ---------------------------------------------------------

ROOT = Path(__file__).resolve().parents[2]
#: What a user reads: the README and the user guide it points to (docs/guide.md).
README = "\n".join(
    (ROOT / name).read_text(encoding="utf-8") for name in ("README.md", "docs/guide.md")
)


def _readme_commands_using_examples() -> list[list[str]]:
    """The README's ``cdpr-tmd ...`` command lines that name a file of ``examples/``,
    split as a shell would (the trailing comment dropped)."""
    out = []
    for line in README.splitlines():
        if line.startswith("cdpr-tmd ") and "examples/" in line:
            argv = shlex.split(line, comments=True)
            if argv not in out:
                out.append(argv)
    return out


def test_the_readme_names_only_example_files_that_exist():
    names = set(re.findall(r"examples/[\w.]+", README))
    assert {"examples/my_case.toml", "examples/laser.csv", "examples/make_laser_csv.py"} <= names
    for name in names:  # a file, or a folder of them (the gallery's examples)
        assert (ROOT / name).is_file() or any((ROOT / name).glob("*.py")), name
    assert "my_case.toml" not in README.replace("examples/my_case.toml", "")
    assert "laser.csv" not in README.replace("examples/laser.csv", "")
    assert "synthetic" in README[README.index("examples/laser.csv") - 400 :].lower()[:1200]


def test_the_shipped_laser_csv_is_synthetic_and_what_its_script_makes():
    import importlib.util

    from cdpr_tmd.studies.measured import read_measured_csv

    spec = importlib.util.spec_from_file_location(
        "make_laser_csv", ROOT / "examples" / "make_laser_csv.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    shipped = (ROOT / "examples" / "laser.csv").read_text(encoding="utf-8")
    assert shipped.startswith("# SYNTHETIC DATA, NOT A MEASUREMENT")
    fresh = mod.laser_csv_text()
    assert fresh.splitlines()[:6] == shipped.splitlines()[:6]  # the same header comment
    t, z = read_measured_csv(ROOT / "examples" / "laser.csv")
    f = io.StringIO(fresh.split("t_s,z1_m\n", 1)[1])
    again = np.loadtxt(f, delimiter=",")
    assert t.size == mod.N_SAMPLES and np.array_equal(again[:, 0], t)
    assert np.allclose(again[:, 1], z, rtol=0.0, atol=1e-9)  # m, the noise is 5e-4


@pytest.mark.slow
def test_the_readme_commands_using_the_example_files_run(tmp_path, monkeypatch, capsys):
    from cdpr_tmd.config import load_case

    monkeypatch.chdir(ROOT)
    commands = _readme_commands_using_examples()
    assert {c[1] for c in commands} >= {"simulate", "calibrate"}, commands
    for argv in commands:
        argv = argv[1:]
        if "--out" in argv:  # into the test's folder, not the checkout
            i = argv.index("--out")
            argv[i + 1] = str(tmp_path / argv[i + 1])
        assert main([*argv, "--json"]) == 0, argv
        s = json.loads(capsys.readouterr().out)
        if argv[0] == "calibrate":  # the fit finds the synthetic response's parameters
            est = {e["name"]: e for e in s["estimates"]}
            lo, hi = est["tmd_stiffness"]["ci95"]
            assert lo <= 19.0 <= hi
    case = load_case("examples/my_case.toml", ["tmd.mass=0.06"])  # the README's API line
    assert (case.x, case.y, case.tmd.stiffness) == (0.2, -0.1, 17.8)
    assert 'load_case("examples/my_case.toml", ["tmd.mass=0.06"])' in README


def test_the_readme_says_exactly_which_commands_take_the_scaling_out_options():
    text = " ".join(README.split())
    m = re.search(r"All commands but `(\w+)` \([^)]*\) and `(\w+)` \([^)]*\) take the "
                  r"scaling-out options", text)  # fmt: skip
    but = set(m.groups())
    from cdpr_tmd.cli.main import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "command").choices
    has = {name for name, p in sub.items()
           if any("--scheduler" in a.option_strings for a in p._actions)}  # fmt: skip
    # explore and animate (issue 20) look at one case: no study, no scaling-out options.
    assert set(sub) - has - {"explore", "animate"} == but == {"simulate", "plot"}
