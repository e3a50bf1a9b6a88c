"""Hardening (issue 6): results files and checkpoint chunks are verified before reuse,
cases are built lazily, write errors name the user's path, leftovers of a killed run
are cleaned, and a replaced results file is announced."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
import xarray as xr

from cdpr_tmd import fileio
from cdpr_tmd.catalog import open_results
from cdpr_tmd.cli.main import main
from cdpr_tmd.config import load_config
from cdpr_tmd.errors import ConfigError, ResultsFileError
from cdpr_tmd.fileio import OutputPathError, atomic_write, atomic_write_text
from cdpr_tmd.model.case import Case
from cdpr_tmd.studies import runner
from cdpr_tmd.studies import sweep as sweep_mod
from cdpr_tmd.studies.responses import run_responses
from cdpr_tmd.studies.runner import IndexedCases, run_cases, study_key
from cdpr_tmd.studies.store import content_sha256, write_dataset
from cdpr_tmd.studies.sweep import run_sweep, sweep_cases
from cdpr_tmd.studies.workspace import workspace_cases
from cdpr_tmd.workflows.paper import sweep_study
from small_grids import SMALL_SWEEP

SETS = sum((["--set", s] for s in SMALL_SWEEP), [])


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory) -> tuple[Path, dict]:
    """A real small sweep results file and the summary of the run that wrote it."""
    out = tmp_path_factory.mktemp("sweep")
    summary = sweep_study(load_config(overrides=SMALL_SWEEP), out, figures=False)
    return out / "sweep.nc", summary


def _copy(src: Path, dst_dir: Path) -> Path:
    dst_dir.mkdir(parents=True, exist_ok=True)
    dst = dst_dir / src.name
    dst.write_bytes(src.read_bytes())
    return dst


def _flip_array_bytes(path: Path, arr: np.ndarray, at: int) -> None:
    """Flip one byte inside the stored bytes of ``arr`` in the file at ``path``."""
    raw = bytearray(path.read_bytes())
    needle = np.ascontiguousarray(arr).tobytes()
    off = raw.find(needle)
    assert off > 0 and raw.count(needle) == 1, "array bytes not found once in the file"
    raw[off + at] ^= 0x20
    path.write_bytes(bytes(raw))


def _rewrite(path: Path, edit) -> None:
    """Open with xarray, apply ``edit(ds) -> ds`` and write the file back (the old
    ``content_sha256`` attribute is kept, as any tool would keep it)."""
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        ds = edit(ds.load())
    path.unlink()
    ds.to_netcdf(path, engine="h5netcdf")


# -- 1. Corrupted results files -------------------------------------------------------


@pytest.mark.slow
def test_flipped_data_bytes_are_refused_by_plot_and_recomputed_by_a_study(
    sweep_file, tmp_path, capsys
):
    src, good = sweep_file
    path = _copy(src, tmp_path)
    ts = open_results(path).settling_time.values
    _flip_array_bytes(path, ts, at=8 * 5 + 7)  # the exponent byte of the 6th value
    # The HDF5 structure and the study key survive: only the data changed.
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        assert ds.attrs["study_key"] == open_results(src).attrs["study_key"]
        assert not np.array_equal(ds.settling_time.values, ts, equal_nan=True)
    with pytest.raises(ResultsFileError, match="does not match its checksum"):
        open_results(path)

    assert main(["plot", str(path)]) == 2
    err = capsys.readouterr().err
    assert "checksum" in err and str(path) in err and "Traceback" not in err

    assert main(["sweep", "--out", str(tmp_path), "--json", "--quiet", *SETS]) == 0
    cap = capsys.readouterr()
    s = json.loads(cap.out)
    assert "checksum" in cap.err and "computing it anew" in cap.err
    assert s["n_computed"] == 13 and s["n_reused"] == 0
    for k in ("optimum_mass", "optimum_stiffness", "optimum_settling_time"):
        assert s[k] == good[k]
    np.testing.assert_array_equal(open_results(path).settling_time.values, ts)
    # Now intact: reused silently.
    assert main(["sweep", "--out", str(tmp_path), "--json", "--quiet", *SETS]) == 0
    cap = capsys.readouterr()
    assert json.loads(cap.out)["n_computed"] == 0 and cap.err == ""


@pytest.mark.slow
def test_flipped_attribute_bytes_are_refused(sweep_file, tmp_path):
    path = _copy(sweep_file[0], tmp_path)
    raw = bytearray(path.read_bytes())
    off = raw.find(b"platform_mass = 1.0")  # inside the config_toml attribute
    assert off > 0
    raw[off + len("platform_mass = ")] = ord("7")
    path.write_bytes(bytes(raw))
    with pytest.raises(ResultsFileError, match="checksum"):
        open_results(path)


@pytest.mark.slow
@pytest.mark.parametrize(
    "edit, match",
    [
        (lambda ds: ds.drop_vars("peak"), "does not match its checksum"),
        (lambda ds: ds.drop_vars("tmd_stiffness"), "does not match its checksum"),
        (lambda ds: _drop_attr(ds, "platform_mass"), "does not match its checksum"),
        (lambda ds: _drop_attr(ds, "content_sha256"), "no content checksum"),
        (lambda ds: ds.assign_attrs(tmd_damping=0.3), "does not match its checksum"),
        (lambda ds: ds.assign(peak=ds.peak * 2), "does not match its checksum"),
    ],
    ids=[
        "drop-variable",
        "drop-coordinate",
        "drop-attribute",
        "drop-checksum",
        "edit-attribute",
        "edit-variable",
    ],  # fmt: skip
)
def test_removed_or_edited_content_is_a_results_file_error(sweep_file, tmp_path, edit, match):
    path = _copy(sweep_file[0], tmp_path)
    _rewrite(path, edit)
    with pytest.raises(ResultsFileError, match=match):
        open_results(path)
    assert main(["plot", str(path), "--out", str(tmp_path / "figs")]) == 2


def _drop_attr(ds: xr.Dataset, name: str) -> xr.Dataset:
    ds = ds.copy()
    del ds.attrs[name]
    return ds


def _refresh_checksum(ds: xr.Dataset) -> xr.Dataset:
    ds = ds.copy()
    ds.attrs["content_sha256"] = content_sha256(ds)
    return ds


@pytest.mark.slow
def test_missing_content_with_a_valid_checksum_is_still_refused(sweep_file, tmp_path):
    """Even a file whose checksum was recomputed after an edit must hold what its study
    needs: a ResultsFileError, never a KeyError or AttributeError later."""
    path = _copy(sweep_file[0], tmp_path)
    _rewrite(path, lambda ds: _refresh_checksum(ds.drop_vars("settling_time_no_tmd")))
    with pytest.raises(ResultsFileError, match="lacks the variable 'settling_time_no_tmd'"):
        open_results(path)
    _rewrite(path, lambda ds: ds)  # still refused after an innocent rewrite
    with pytest.raises(ResultsFileError):
        open_results(path)
    path = _copy(sweep_file[0], tmp_path / "b")
    _rewrite(path, lambda ds: _refresh_checksum(_drop_attr(ds, "platform_mass")))
    with pytest.raises(ResultsFileError, match="lacks the attribute.*platform_mass"):
        open_results(path)
    path = _copy(sweep_file[0], tmp_path / "c")
    _rewrite(path, lambda ds: _refresh_checksum(ds.assign(peak=ds.peak.T)))
    with pytest.raises(ResultsFileError, match="dimensions"):
        open_results(path)


@pytest.mark.slow
def test_a_study_over_an_edited_file_recomputes_it(sweep_file, tmp_path, capsys):
    path = _copy(sweep_file[0], tmp_path)
    _rewrite(path, lambda ds: _refresh_checksum(_drop_attr(ds, "platform_mass")))
    cfg = load_config(overrides=SMALL_SWEEP)
    s = sweep_study(cfg, tmp_path, figures=False)  # not a KeyError
    assert s["n_computed"] == 13 and s["mass_ratio"] == sweep_file[1]["mass_ratio"]
    assert "platform_mass" in capsys.readouterr().err
    assert open_results(path).attrs["platform_mass"] == 1.0


@pytest.mark.slow
def test_responses_file_checksum_and_schema(tmp_path):
    case = Case().with_tmd(mass=0.06, stiffness=17.8)
    ds = run_responses({"tmd": case}, n_samples=101, created="now")
    path = write_dataset(ds, tmp_path / "responses.nc")
    back = open_results(path, study="responses")
    assert back.attrs["content_sha256"] == content_sha256(back)
    _rewrite(path, lambda d: _refresh_checksum(d.drop_vars("z2_tmd")))
    with pytest.raises(ResultsFileError, match="z2_tmd"):
        open_results(path)
    path = write_dataset(ds, tmp_path / "r2.nc")
    _rewrite(path, lambda d: _refresh_checksum(_drop_attr(d, "tmd_tmd_mass")))
    with pytest.raises(ResultsFileError, match="tmd_tmd_mass"):
        open_results(path)


# -- 1b. Corrupted checkpoint chunks --------------------------------------------------


class Interrupt(Exception):
    pass


def _interrupted_sweep(out: Path, n_chunks: int) -> list[Path]:
    cfg = load_config(overrides=SMALL_SWEEP)
    calls = []

    def stop(i):
        calls.append(i)
        if len(calls) == n_chunks:
            raise Interrupt

    with pytest.raises(Interrupt):
        sweep_study(cfg, out, chunk_size=4, on_chunk_done=stop, figures=False)
    return sorted((out / ".checkpoints").glob("*/chunk_*.npy"))


@pytest.mark.slow
def test_corrupted_checkpoint_chunks_are_recomputed(sweep_file, tmp_path, capsys):
    out = tmp_path / "a"
    chunks = _interrupted_sweep(out, 3)
    assert [p.name[:11] for p in chunks] == ["chunk_00000", "chunk_00001", "chunk_00002"]
    # Chunk 0: one byte flipped in its data; chunk 1: truncated; chunk 2 intact.
    arr = np.load(chunks[0])
    _flip_array_bytes(chunks[0], arr, at=8 * 1 + 2)
    chunks[1].write_bytes(chunks[1].read_bytes()[:-10])
    s = sweep_study(load_config(overrides=SMALL_SWEEP), out, chunk_size=4, figures=False)
    assert s["n_reused"] == 4 and s["n_computed"] == 9
    err = capsys.readouterr().err
    assert "2 checkpoint chunk(s)" in err and "recomputed" in err
    a = open_results(out / "sweep.nc")
    ref = open_results(sweep_file[0])
    for name in ref.variables:
        np.testing.assert_array_equal(a[name].values, ref[name].values)


def test_a_chunk_moved_to_another_index_is_not_reused(tmp_path):
    base = Case()
    cases = [base.with_tmd(mass=m, stiffness=k) for m in (0.05, 0.07) for k in (12, 16, 20)]
    key = study_key("moved")
    ref, _ = run_cases(cases, key=key, chunk_size=3)

    def stop_after_first(i):
        raise Interrupt

    with pytest.raises(Interrupt):
        run_cases(cases, key=key, checkpoint_dir=tmp_path, chunk_size=3,
                  on_chunk_done=stop_after_first)  # fmt: skip
    (c0,) = (tmp_path / key).glob("chunk_00000.*.npy")
    # Chunk 0's file (with its own, valid checksum) copied in as chunk 1.
    (tmp_path / key / c0.name.replace("chunk_00000", "chunk_00001")).write_bytes(c0.read_bytes())
    raw, stats = run_cases(cases, key=key, checkpoint_dir=tmp_path, chunk_size=3)
    assert stats.n_reused == 3 and stats.n_rejected_chunks == 1 and stats.n_computed == 3
    np.testing.assert_array_equal(raw, ref)


# -- 3. Lazy cases ---------------------------------------------------------------------


def test_case_sources_of_huge_grids_are_instant_and_exact():
    case = Case()
    masses = np.linspace(0.01, 0.2, 100_000)
    stiff = np.linspace(1.0, 30.0, 200_000)
    t0 = time.perf_counter()
    src = sweep_cases(case, masses, stiff)
    assert len(src) == 1 + 100_000 * 200_000
    xs = np.linspace(0.0, 0.3, 50_000)
    ys = np.linspace(-0.3, 0.0, 40_000)
    ws = workspace_cases(case.with_tmd(0.06, 17.8), xs, ys)
    assert len(ws) == 2 * 50_000 * 40_000
    assert time.perf_counter() - t0 < 1.0
    # Any chunk is built on demand and equals the eager construction.
    last = len(src) - 1
    assert src.build(0, 2) == [
        case.without_tmd(),
        case.with_tmd(mass=masses[0], stiffness=stiff[0]),
    ]
    assert src.build(last, last + 1) == [case.with_tmd(mass=masses[-1], stiffness=stiff[-1])]
    i = 1 + 7 * stiff.size + 11
    assert src.build(i, i + 1)[0] == case.with_tmd(mass=masses[7], stiffness=stiff[11])
    n = xs.size * ys.size
    p = 3 * xs.size + 5
    tmd = case.with_tmd(0.06, 17.8)
    assert ws.build(p, p + 1) == [tmd.without_tmd().at_pose(xs[5], ys[3])]
    assert ws.build(n + p, n + p + 1) == [tmd.at_pose(xs[5], ys[3])]
    with pytest.raises(IndexError):
        src.build(last, last + 2)


def test_runner_builds_and_packs_one_chunk_at_a_time(monkeypatch):
    built = []
    packed_sizes = []
    built_before_first_pack = []
    real_pack = runner.pack_by_model

    def counting_pack(cases):
        cases = list(cases)
        if not packed_sizes:
            built_before_first_pack.append(len(built))
        packed_sizes.append(len(cases))
        return real_pack(cases)

    monkeypatch.setattr(runner, "pack_by_model", counting_pack)
    base = Case()
    grid = [(m, k) for m in (0.05, 0.08, 0.11) for k in (10.0, 14.0, 18.0, 22.0)]

    def case_at(i):
        built.append(i)
        return base.without_tmd() if i == 0 else base.with_tmd(*grid[i - 1])

    src = IndexedCases(13, case_at)
    lazy, stats = run_cases(src, key=study_key("lazy"), chunk_size=4)
    assert built_before_first_pack == [4]  # nothing else was built before running
    assert packed_sizes == [4, 4, 4, 1] and sorted(built) == list(range(13))
    eager = [base.without_tmd()] + [base.with_tmd(*g) for g in grid]
    monkeypatch.setattr(runner, "pack_by_model", real_pack)
    ref, _ = run_cases(eager, key=study_key("lazy"), chunk_size=13)
    np.testing.assert_array_equal(lazy, ref)  # chunking and laziness change nothing
    ds, _ = run_sweep(base, np.array([0.05, 0.08, 0.11]), np.array([10.0, 14, 18, 22]),
                      chunk_size=5)  # fmt: skip
    np.testing.assert_array_equal(ds.settling_time.values.ravel(), ref[1:, 1])


def test_executor_queue_is_bounded_and_results_equal(monkeypatch):
    """Through the executor hook, chunks are also built one at a time and at most
    ``max_pending`` are outstanding."""

    class Done:
        def __init__(self, value):
            self.value = value
            self.collected = False

        def result(self):
            self.collected = True
            return self.value

    class Recorder:
        def __init__(self):
            self.futures = []
            self.max_outstanding = 0

        def submit(self, fn, *args):
            f = Done(fn(*args))
            self.futures.append(f)
            out = sum(not g.collected for g in self.futures)
            self.max_outstanding = max(self.max_outstanding, out)
            return f

    base = Case()
    cases = [base.with_tmd(mass=0.05 + 0.01 * i, stiffness=15.0) for i in range(10)]
    ex = Recorder()
    remote, stats = run_cases(cases, key=study_key("q"), chunk_size=2, executor=ex,
                              max_pending=2)  # fmt: skip
    assert len(ex.futures) == 5 and ex.max_outstanding == 2
    assert all(f.collected for f in ex.futures) and stats.n_computed == 10
    local, _ = run_cases(cases, key=study_key("q"), chunk_size=2)
    np.testing.assert_array_equal(local, remote)


# -- 6. Write errors name the user's path ------------------------------------------------


def test_csv_under_a_file_names_the_path(tmp_path, capsys):
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    target = blocker / "z.csv"
    assert main(["simulate", "--csv", str(target), "--samples", "20"]) == 2
    err = capsys.readouterr().err
    assert str(target) in err and "is a file, not a folder" in err
    assert ".partial" not in err and "Traceback" not in err


def test_out_under_a_file_names_the_option_and_path(tmp_path, capsys):
    blocker = tmp_path / "somefile"
    blocker.write_text("x")
    for cmd in ("sweep", "figures"):
        assert main([cmd, "--out", str(blocker / "sub"), "--quiet", *SETS]) == 2
        err = capsys.readouterr().err
        assert "--out" in err and str(blocker / "sub") in err and ".partial" not in err
    assert main(["sweep", "--out", str(blocker), "--quiet", *SETS]) == 2
    assert "is a file, not a folder" in capsys.readouterr().err


@pytest.mark.parametrize("where", ["mkstemp", "replace"])
def test_unwritable_folder_names_the_final_path_never_the_partial(tmp_path, monkeypatch, where):
    """A read-only folder (simulated: the tests run as root, where chmod does not block
    writes): the error names the file asked for, with the option if one is given."""
    target = tmp_path / "z.csv"

    def denied(*args, **kwargs):
        raise PermissionError(13, "Permission denied", str(tmp_path / ".z.csv.1.abc.partial"))

    if where == "mkstemp":
        monkeypatch.setattr(fileio.tempfile, "mkstemp", denied)
    else:
        monkeypatch.setattr(fileio.os, "replace", denied)
    with pytest.raises(OutputPathError) as info:
        atomic_write_text(target, "data")
    msg = str(info.value)
    assert ".partial" not in msg and str(target) in msg and "permission denied" in msg
    assert isinstance(info.value, ConfigError) and isinstance(info.value, OSError)
    with pytest.raises(OutputPathError, match=r"^--csv: cannot write .*z\.csv"):
        atomic_write_text(target, "data", key="--csv")
    assert [p.name for p in tmp_path.iterdir()] == []  # no temporary file left
    rc = main(["simulate", "--csv", str(target), "--samples", "20"])
    assert rc == 2


def test_unwritable_out_folder_is_named_before_any_work(tmp_path, monkeypatch, capsys):
    """``--out`` into a read-only folder (simulated) names that folder, not a checkpoint
    folder or a temporary file, and nothing runs."""
    out = tmp_path / "ro"
    out.mkdir()

    def denied(*args, **kwargs):
        raise PermissionError(13, "Permission denied", str(out / ".x.1.abc.partial"))

    monkeypatch.setattr(fileio.tempfile, "mkstemp", denied)
    monkeypatch.setattr(sweep_mod, "run_cases", lambda *a, **k: pytest.fail("ran a study"))
    assert main(["sweep", "--out", str(out), "--quiet", *SETS]) == 2
    err = capsys.readouterr().err
    assert f"{out}: cannot write into this folder: permission denied" in err
    assert ".partial" not in err and ".checkpoints" not in err
    assert list(out.iterdir()) == []


def test_atomic_write_onto_a_folder(tmp_path):
    with pytest.raises(OutputPathError, match="is a folder, not a file"):
        atomic_write(tmp_path, lambda p: p.write_text("x"))


# -- 7. Leftovers and overwrites ---------------------------------------------------------


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


@pytest.mark.slow
def test_leftovers_of_a_killed_run_are_cleaned(tmp_path):
    out = tmp_path
    dead = _dead_pid()
    stale = [
        out / f".sweep.nc.{dead}.k3j_x9ab.partial",
        out / ".fig10_sweep_heatmap.png.abcd1234.partial",  # written before pids were named
    ]
    live = out / f".report.md.{os.getpid()}.zz11yy22.partial"  # a writer still running
    for p in (*stale, live):
        p.write_bytes(b"half")
    ck = out / ".checkpoints"
    orphan = ck / "0123456789abcdef0123"  # killed before its manifest was written
    orphan.mkdir(parents=True)
    (orphan / "chunk_00000.x.npy").write_bytes(b"junk")
    half_made = ck / f".0123456789abcdef0124.{dead}.x1y2z3ab.partial"  # killed mid-creation
    half_made.mkdir()
    (half_made / "manifest.json").write_text("{}")
    other = ck / "fedcba9876543210fedc"  # another configuration's resumable run
    other.mkdir()
    (other / "manifest.json").write_text("{}")
    inner = other / f".chunk_00003.npy.{dead}.q1w2e3r4.partial"
    inner.write_bytes(b"half")
    (other / "chunk_00001.ab.npy").write_bytes(b"kept")

    sweep_study(load_config(overrides=SMALL_SWEEP), out, figures=False)
    assert not any(p.exists() for p in stale)
    assert live.exists()
    assert not orphan.exists() and not inner.exists() and not half_made.exists()
    assert (other / "manifest.json").exists() and (other / "chunk_00001.ab.npy").exists()
    assert (out / "sweep.nc").is_file()
    assert sorted(p.name for p in out.iterdir() if p.name.endswith(".partial")) == [live.name]


@pytest.mark.slow
def test_replacing_results_of_another_configuration_is_announced(sweep_file, tmp_path, capsys):
    path = _copy(sweep_file[0], tmp_path)
    old_key = open_results(path).attrs["study_key"]
    assert main(["sweep", "--out", str(tmp_path), "--quiet", *SETS, "--set",
                 "tmd.damping=0.3"]) == 0  # fmt: skip
    err = capsys.readouterr().err
    assert str(path) in err and "different configuration" in err and "replacing it" in err
    assert old_key in err
    assert open_results(path).attrs["tmd_damping"] == 0.3
    # The same configuration again: reused, nothing said.
    assert main(["sweep", "--out", str(tmp_path), "--quiet", *SETS, "--set",
                 "tmd.damping=0.3"]) == 0  # fmt: skip
    assert capsys.readouterr().err == ""


def test_written_checksum_matches_and_h5py_edit_is_caught(sweep_file, tmp_path):
    path = _copy(sweep_file[0], tmp_path)
    ds = open_results(path)
    assert ds.attrs["content_sha256"] == content_sha256(ds)
    with h5py.File(path, "a") as f:
        f["peak"][0, 0] = 123.0
    with pytest.raises(ResultsFileError, match="checksum"):
        open_results(path)
