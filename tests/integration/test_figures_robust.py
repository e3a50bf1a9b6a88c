"""Figures from results with holes: all, part or all-but-one of the points unsettled,
constant values, non-positive values on a log scale, failed runs, one-point grids.

Every figure must be written (unsettled points marked with a counted legend entry),
or refused with a one-line :class:`~cdpr_tmd.errors.CdprTmdError`; never a traceback
from matplotlib after the results were written.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

from cdpr_tmd.catalog import figures_of
from cdpr_tmd.cli.main import main
from cdpr_tmd.errors import CdprTmdError
from cdpr_tmd.output import plots
from cdpr_tmd.output.plots import (
    FigureError,
    cell_edges,
    color_norm,
    plot_response,
    save,
    save_figures,
    status_masks,
)
from small_grids import SMALL_SWEEP, SMALL_WS


def _sets(items):
    return sum((["--set", s] for s in items), [])


@pytest.fixture
def legends(monkeypatch):
    """Record every legend text of every figure saved, by file stem."""
    seen: dict[str, list[str]] = {}
    original = plots.save

    def spy(fig, paths, **kwargs):
        texts = []
        for leg in list(fig.legends) + [ax.get_legend() for ax in fig.axes]:
            if leg is not None:
                texts += [t.get_text() for t in leg.get_texts()]
        for p in paths:
            seen[p.stem if hasattr(p, "stem") else str(p)] = texts
        return original(fig, paths, **kwargs)

    monkeypatch.setattr(plots, "save", spy)
    return seen


def _sweep_ds(ts, status=None, peak=None) -> xr.Dataset:
    ts = np.asarray(ts, dtype=float)
    m = 0.05 + 0.01 * np.arange(ts.shape[0])
    k = 10.0 + 2.0 * np.arange(ts.shape[1])
    if status is None:
        status = np.where(np.isfinite(ts), 0, 1)
    if peak is None:
        peak = np.full(ts.shape, 0.05)
    return xr.Dataset(
        {
            "settling_time": (("tmd_mass", "tmd_stiffness"), ts),
            "status": (("tmd_mass", "tmd_stiffness"), np.asarray(status, dtype=np.int32)),
            "peak": (("tmd_mass", "tmd_stiffness"), np.asarray(peak, dtype=float)),
            "t_end": (("tmd_mass", "tmd_stiffness"), np.full(ts.shape, 0.01)),
            "settling_time_no_tmd": ((), np.nan),
            "status_no_tmd": ((), np.int32(1)),
            "peak_no_tmd": ((), 0.05),
        },
        coords={"tmd_mass": m, "tmd_stiffness": k},
        attrs={"study": "sweep", "tmd_damping": 0.25, "platform_mass": 1.0},
    )


def _workspace_ds(t_no, t_tm, st_no=None, st_tm=None, symmetric=1) -> xr.Dataset:
    t_no = np.asarray(t_no, dtype=float)
    t_tm = np.asarray(t_tm, dtype=float)
    ny, nx = t_no.shape
    xs = np.linspace(0.0, 0.3, nx)
    ys = np.linspace(-0.3, 0.0, ny)
    with np.errstate(divide="ignore", invalid="ignore"):
        red = 100.0 * (1.0 - t_tm / t_no)
    data = {
        "settling_time_no_tmd": (("y", "x"), t_no),
        "settling_time_tmd": (("y", "x"), t_tm),
        "reduction_percent": (("y", "x"), red),
        "peak_no_tmd": (("y", "x"), np.full(t_no.shape, 0.05)),
        "peak_tmd": (("y", "x"), np.full(t_no.shape, 0.05)),
    }
    for name, st, t in (("status_no_tmd", st_no, t_no), ("status_tmd", st_tm, t_tm)):
        st = np.where(np.isfinite(t), 0, 1) if st is None else st
        data[name] = (("y", "x"), np.asarray(st, dtype=np.int32))
    return xr.Dataset(
        data,
        coords={"x": xs, "y": ys},
        attrs={"study": "workspace", "mirror_symmetric": symmetric, "tmd_mass": 0.057,
               "tmd_stiffness": 22.6, "tmd_damping": 0.25},
    )  # fmt: skip


def _written_ok(paths):
    assert paths
    for p in paths:
        assert p.exists() and p.stat().st_size > 1000, p
        if p.suffix == ".png":
            assert p.read_bytes().startswith(b"\x89PNG")


# --- colour scales and masks -----------------------------------------------------------


def test_color_norm_handles_empty_single_constant_and_non_positive():
    assert color_norm(np.full((3, 3), np.nan), log=True) is None
    assert color_norm(np.array([np.inf, -np.inf])) is None
    one = color_norm(np.array([np.nan, 2.5, np.nan]), log=True)
    assert one.vmin < 2.5 < one.vmax and type(one).__name__ == "LogNorm"
    const = color_norm(np.full(4, 7.0))
    assert const.vmin < 7.0 < const.vmax
    zero = color_norm(np.zeros(3))
    assert zero.vmin < 0.0 < zero.vmax
    # A log scale with a non-positive value falls back to linear over all of them.
    mixed = color_norm(np.array([-5.0, 0.0, 10.0]), log=True)
    assert type(mixed).__name__ == "Normalize" and (mixed.vmin, mixed.vmax) == (-5.0, 10.0)


def test_status_masks_separate_not_settled_failed_and_missing():
    v = np.array([[1.0, np.nan, np.nan], [np.inf, 2.0, np.nan]])
    masks = status_masks(v, np.array([[0, 1, 2], [0, 0, 4]]))
    assert masks["not settled"].tolist() == [[False, True, False], [False, False, False]]
    assert masks["failed"].tolist() == [[False, False, True], [False, False, True]]
    assert masks["no value"].tolist() == [[False, False, False], [True, False, False]]
    # Two statuses (the reduction map): failed wins over not settled.
    both = status_masks(np.full(2, np.nan), np.array([1, 1]), np.array([0, 3]))
    assert both["not settled"].tolist() == [True, False]
    assert both["failed"].tolist() == [False, True]
    # Without statuses a NaN is "not settled".
    assert status_masks(np.array([np.nan, 1.0]))["not settled"].tolist() == [True, False]


def test_cell_edges_single_and_several_centres():
    np.testing.assert_allclose(cell_edges([1.0, 2.0, 4.0]), [0.5, 1.5, 3.0, 5.0])
    e = cell_edges([0.0])
    assert e[0] < 0.0 < e[1]
    e = cell_edges([0.05])
    assert e[0] < 0.05 < e[1]


# --- sweep -----------------------------------------------------------------------------

SWEEP_CASES = {
    "all_nan": np.full((3, 4), np.nan),
    "part_nan": np.array([[3.0, np.nan, 5.0, 9.0], [np.nan, np.nan, 4.0, 6.0], [2.5, 3.5, np.nan, 7.0]]),
    "one_finite": np.array([[np.nan, np.nan], [4.2, np.nan]]),
    "constant": np.full((2, 3), 5.0),
    "non_positive": np.array([[0.0, 1.0], [2.0, 3.0]]),
    "single_point": np.array([[np.nan]]),
    "single_row": np.array([[2.0, np.nan, 3.0]]),
}  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize("name", list(SWEEP_CASES))
def test_sweep_figures_draw_with_holes(tmp_path, legends, name):
    ts = SWEEP_CASES[name]
    paths = save_figures(figures_of(_sweep_ds(ts)), tmp_path)
    _written_ok(paths)
    assert {p.stem for p in paths} == {"fig10_sweep_surface", "fig10_sweep_heatmap"}
    n_bad = int(np.count_nonzero(~np.isfinite(ts)))
    if n_bad:
        for stem in ("fig10_sweep_surface", "fig10_sweep_heatmap"):
            assert f"not settled ({n_bad})" in legends[stem], (stem, legends[stem])


@pytest.mark.slow
def test_sweep_failed_points_are_marked_apart_from_unsettled(tmp_path, legends):
    ts = np.array([[3.0, np.nan, np.nan], [4.0, 5.0, np.nan]])
    status = np.array([[0, 1, 2], [0, 0, 3]])
    save_figures(figures_of(_sweep_ds(ts, status)), tmp_path, ("png",))
    heat = legends["fig10_sweep_heatmap"]
    assert "not settled (1)" in heat and "failed (2)" in heat
    assert any(t.startswith("optimum 0.050 kg") for t in heat)


@pytest.mark.slow
def test_sweep_without_status_variable_marks_nan_as_not_settled(tmp_path, legends):
    ds = _sweep_ds(np.array([[np.nan, 2.0], [3.0, np.nan]])).drop_vars("status")
    _written_ok(save_figures(figures_of(ds), tmp_path, ("png",)))
    assert "not settled (2)" in legends["fig10_sweep_heatmap"]


# --- workspace -------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize(
    "t_no, t_tm",
    [
        (np.full((3, 3), np.nan), np.full((3, 3), np.nan)),  # nothing settled
        (np.full((3, 3), np.nan), np.full((3, 3), 3.0)),  # constant with TMD, no reduction
        (
            np.array([[160.0, np.nan, 150.0], [165.0, 163.0, np.nan], [164.0, 162.0, 161.0]]),
            np.array([[4.0, 5.0, np.nan], [3.0, 3.5, 4.5], [np.nan, 4.0, 4.2]]),
        ),  # partly settled
        (np.array([[0.0, 1.0, 2.0]] * 3), np.ones((3, 3))),  # a zero settling time: -inf %
    ],
    ids=["all_nan", "no_tmd_nan", "part_nan", "zero_time"],
)
def test_workspace_figures_draw_with_holes(tmp_path, legends, t_no, t_tm):
    ds = _workspace_ds(t_no, t_tm)
    paths = save_figures(figures_of(ds), tmp_path)
    _written_ok(paths)
    stems = {p.stem for p in paths}
    for stem in ("fig13_workspace_no_tmd", "fig14_workspace_tmd", "fig15_workspace_reduction"):
        assert stem in stems and f"{stem}_full" in stems
    n_no = int(np.count_nonzero(np.isnan(t_no)))
    if n_no:
        assert f"not settled ({n_no})" in legends["fig13_workspace_no_tmd"]
    n_red = int(np.count_nonzero(np.isnan(t_no) | np.isnan(t_tm)))
    if n_red:
        assert f"not settled ({n_red})" in legends["fig15_workspace_reduction"]
    if np.any(t_no == 0.0):  # settled both ways but no finite reduction: "no value"
        assert any(t.startswith("no value") for t in legends["fig15_workspace_reduction"])


@pytest.mark.slow
def test_workspace_single_pose(tmp_path):
    ds = _workspace_ds(np.array([[np.nan]]), np.array([[3.0]]))
    paths = save_figures(figures_of(ds), tmp_path, ("png",))
    _written_ok(paths)
    assert not any("_full" in p.stem for p in paths)  # one pose: nothing to mirror


# --- responses and model curves --------------------------------------------------------


def _responses_ds(z1, status=1) -> xr.Dataset:
    n = len(z1)
    t = np.linspace(0.0, 0.01, n)
    return xr.Dataset(
        {
            "z1_tmd": (("time_tmd",), np.asarray(z1, dtype=float)),
            "z2_tmd": (("time_tmd",), np.asarray(z1, dtype=float) * 2),
            "settling_time_tmd": ((), np.nan),
            "band_tmd": ((), np.nan),
            "peak_tmd": ((), np.nan),
            "status_tmd": ((), np.int32(status)),
        },
        coords={"time_tmd": t},
        attrs={"study": "responses", "labels": "tmd", "tmd_tmd_enabled": 1,
               "tmd_tmd_mass": 0.057, "tmd_tmd_stiffness": 22.6, "tmd_tmd_damping": 0.25},
    )  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize(
    "z1, status, note",
    [
        ([0.0, 0.01, np.nan, -0.02, 0.005], 1, "not settled by t_max"),
        ([np.nan, np.inf, -np.inf], 2, "failed (status 2)"),
        ([0.0, 0.0], 0, None),
    ],
)
def test_responses_draw_unsettled_and_non_finite(tmp_path, legends, z1, status, note):
    paths = save_figures(figures_of(_responses_ds(z1, status)), tmp_path)
    _written_ok(paths)
    if note:
        assert note in legends["fig12_response_tmd"]


@pytest.mark.slow
def test_plot_response_with_nan_band_and_empty_arrays(tmp_path):
    _written_ok(
        save(
            plot_response(np.array([]), np.array([]), band=float("nan")), [tmp_path / "empty.png"]
        )
    )
    _written_ok(
        save(
            plot_response(
                np.array([0.0, 1.0]), np.array([np.nan, np.nan]), settling_time=float("nan")
            ),
            [tmp_path / "nan.svg"],
        )
    )


@pytest.mark.slow
def test_model_curves_with_nan_values_and_no_curves(tmp_path):
    z = np.linspace(-0.1, 0.1, 5)
    ds = xr.Dataset(
        {
            "spring_force": (("stiffness", "z"), np.array([[np.nan, 1, 0, -1, np.inf]])),
            "damper_force": (("velocity", "z"), np.zeros((0, 5))),
        },
        coords={"z": z, "stiffness": [5000.0], "velocity": np.zeros(0)},
        attrs={"study": "model_curves", "rest_length": 0.6364, "pretension": 50.0,
               "cable_damping": 0.6},
    )  # fmt: skip
    _written_ok(save_figures(figures_of(ds), tmp_path, ("png",)))


# --- drawing writes nothing; the caller saves ----------------------------------------------


@pytest.mark.slow
def test_drawing_functions_return_figures_and_write_no_file(tmp_path, monkeypatch):
    """figures_of and plot_response only draw: no file appears (not even in the working
    folder), the figures come back by file stem; save_figures writes each in each format
    and closes them."""
    import matplotlib.pyplot as plt
    from matplotlib.figure import Figure

    monkeypatch.chdir(tmp_path)
    ws = _workspace_ds(np.full((3, 3), 160.0), np.full((3, 3), 4.0))
    figs = {}
    for ds in (_sweep_ds(np.array([[3.0, 4.0], [5.0, np.nan]])), ws, _responses_ds([0.0, 0.01])):
        figs.update(figures_of(ds))
    single = plot_response(np.array([0.0, 1.0]), np.array([0.0, 0.01]), band=0.001)
    assert list(tmp_path.iterdir()) == []
    assert isinstance(single, Figure)
    plt.close(single)
    stems = {"fig10_sweep_surface", "fig10_sweep_heatmap", "fig12_response_tmd"}
    stems |= {f"{s}{f}" for s in ("fig13_workspace_no_tmd", "fig14_workspace_tmd",
              "fig15_workspace_reduction") for f in ("", "_full")}  # fmt: skip
    assert set(figs) == stems
    assert all(isinstance(f, Figure) for f in figs.values())
    out = tmp_path / "figs"
    paths = save_figures(figs, out)
    assert paths == [out / f"{s}.{ext}" for s in figs for ext in ("png", "svg")]
    _written_ok(paths)
    assert sorted(p.name for p in out.iterdir()) == sorted(p.name for p in paths)
    assert not any(plt.fignum_exists(f.number) for f in figs.values())


# --- what cannot be drawn is a one-line error ---------------------------------------------


def test_unknown_study_and_missing_variable_are_figure_errors(tmp_path):
    with pytest.raises(FigureError, match="no figures for study"):
        figures_of(xr.Dataset(attrs={"study": "nope"}))
    ds = _sweep_ds(np.ones((2, 2))).drop_vars("settling_time")
    with pytest.raises(CdprTmdError, match="cannot draw fig10_sweep_surface.*settling_time"):
        figures_of(ds)
    assert issubclass(FigureError, CdprTmdError)


# --- real studies through the command line -----------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("t_max, n_settled", [(0.01, 0), (4.0, 1), (8.0, None)])
def test_cli_sweep_with_unsettled_points_writes_its_figures(tmp_path, capsys, t_max, n_settled):
    """t_max = 0.01 s: nothing settles (the log heat map used to raise 'Invalid vmin or
    vmax' after sweep.nc was written); 4 s: a single point settles; 8 s: some do."""
    out = tmp_path / "s"
    args = ["sweep", "--out", str(out), "--json", "--quiet", "--set", f"solver.t_max={t_max}"]
    assert main([*args, *_sets(SMALL_SWEEP)]) == 0
    summary = json.loads(capsys.readouterr().out)
    ds = xr.open_dataset(out / "sweep.nc", engine="h5netcdf")
    settled = int(np.count_nonzero(ds["status"].values == 0))
    ds.close()
    if n_settled is not None:
        assert settled == n_settled
    else:
        assert 0 < settled < 12
    assert summary["n_not_settled"] == 12 - settled
    for stem in ("fig10_sweep_surface", "fig10_sweep_heatmap"):
        for ext in ("png", "svg"):
            assert (out / f"{stem}.{ext}").stat().st_size > 5000
    # and the file redraws on its own
    (out / "fig10_sweep_heatmap.png").unlink()
    assert main(["plot", str(out / "sweep.nc")]) == 0
    assert (out / "fig10_sweep_heatmap.png").stat().st_size > 5000


@pytest.mark.slow
def test_cli_workspace_nothing_settled_writes_its_figures(tmp_path, capsys):
    out = tmp_path / "w"
    args = ["workspace", "--out", str(out), "--json", "--quiet", "--set", "solver.t_max=0.01"]
    assert main([*args, *_sets(SMALL_WS)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["n_not_settled_no_tmd"] == summary["n_not_settled_tmd"] == 9
    for stem in ("fig13_workspace_no_tmd", "fig14_workspace_tmd", "fig15_workspace_reduction"):
        for suffix in ("", "_full"):
            assert (out / f"{stem}{suffix}.png").stat().st_size > 5000


@pytest.mark.slow
def test_cli_figures_unsettled_responses(tmp_path, capsys):
    out = tmp_path / "f"
    assert main(["figures", "--out", str(out), "--json", "--set", "solver.t_max=0.01"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["responses"]["tmd"]["settling_time"] is None
    for stem in ("fig06_spring_force", "fig07_damper_force", "fig11_response_no_tmd",
                 "fig12_response_tmd"):  # fmt: skip
        assert (out / f"{stem}.png").stat().st_size > 5000
