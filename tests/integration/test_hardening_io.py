"""Issue 15, classes 1-3 (files and CLI): nothing that is not a regular file is ever
renamed over (devices, FIFOs, sockets, symlinks are written through, kept or refused);
an input file that is a FIFO, a directory, a device or a dangling symlink is refused at
once, saying what it is; ordinary-looking input that used to end in a traceback (huge
integers, a non-ASCII digit in ``--set``, a grid that cannot fit in memory, a closed
stdout, an empty output path) exits 2 with one line.

Every test here fails on the code before the fix (eb508f3) except these guards of what
was already right: ``--set tmd.mass=`` a 4000-digit integer, ``--set tmd.1000000000.mass``,
and the empty CONFIG / ``--measured`` / ``plot`` FILE / ``--out`` paths.
"""

from __future__ import annotations

import os
import select
import socket
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from cdpr_tmd import fileio
from cdpr_tmd.catalog import get_study
from cdpr_tmd.cli.main import build_parser, main
from cdpr_tmd.config import grids, load_config
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.fileio import OutputPathError, atomic_write_text
from cdpr_tmd.workflows.driver import prepare

SRC = str(Path(__file__).resolve().parents[2] / "src")
FAST = ["--samples", "20", "--set", "solver.t_max=1"]


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = SRC + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _one_error_line(capsys, *must: str) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = [ln for ln in err.splitlines() if ln.startswith("cdpr-tmd: error:")]
    assert len(lines) == 1, err
    for m in must:
        assert m in lines[0], lines[0]
    return lines[0]


def _bounded(fn, timeout: float, fifo: Path | None = None):
    """``fn()`` in a thread; fail (and unblock a reader of ``fifo``) if it takes longer
    than ``timeout`` s, instead of hanging the test run."""
    box: dict = {}

    def target():
        try:
            box["value"] = fn()
        except BaseException as exc:  # noqa: BLE001 - handed back to the test
            box["error"] = exc

    t = threading.Thread(target=target, daemon=True)
    t.start()
    t.join(timeout)
    if t.is_alive():
        if fifo is not None:  # a reader blocked in open(): feed it bad TOML, so it stops
            fd = os.open(fifo, os.O_WRONLY | os.O_NONBLOCK)
            os.write(fd, b"= not toml\n")
            os.close(fd)
            t.join(timeout)
        pytest.fail(f"still running after {timeout} s (blocked)")
    if "error" in box:
        raise box["error"]
    return box.get("value")


def _is_dev_null_intact() -> bool:
    return stat.S_ISCHR(os.stat("/dev/null").st_mode)


needs_dev_null = pytest.mark.skipif(not os.path.exists("/dev/null"), reason="no /dev/null")


# -- 1. Destructive writes --------------------------------------------------------------


@needs_dev_null
def test_a_symlink_to_a_device_is_written_through_and_kept(tmp_path):
    link = tmp_path / "out.csv"
    link.symlink_to("/dev/null")
    atomic_write_text(link, "t_s,z1_m\n0,0\n", key="--csv")
    assert link.is_symlink() and os.readlink(link) == "/dev/null"
    assert _is_dev_null_intact()
    assert list(tmp_path.iterdir()) == [link]  # no temporary left beside it


@pytest.mark.slow
@needs_dev_null
@pytest.mark.parametrize("option, name", [("--csv", "out.csv"), ("--plot", "out.png")])
def test_simulate_writes_through_a_device_named_like_its_output(tmp_path, capsys, option, name):
    link = tmp_path / name
    link.symlink_to("/dev/null")
    assert main(["simulate", *FAST, option, str(link)]) == 0
    assert "settling time" in capsys.readouterr().out
    assert link.is_symlink() and os.readlink(link) == "/dev/null"
    assert _is_dev_null_intact()


def test_a_symlink_to_a_regular_file_keeps_the_link_and_the_mode(tmp_path):
    real = tmp_path / "data" / "real.csv"
    real.parent.mkdir()
    real.write_text("old\n")
    real.chmod(0o640)
    link = tmp_path / "out.csv"
    link.symlink_to(real)
    atomic_write_text(link, "new\n")
    assert link.is_symlink() and link.resolve() == real
    assert real.read_text() == "new\n"
    assert stat.S_IMODE(real.stat().st_mode) == 0o640
    assert sorted(p.name for p in real.parent.iterdir()) == ["real.csv"]


def test_a_fifo_with_no_reader_is_refused_not_replaced(tmp_path):
    fifo = tmp_path / "out.csv"
    os.mkfifo(fifo)
    with pytest.raises(OutputPathError, match="--csv: cannot write .*FIFO .*no reader"):
        _bounded(lambda: atomic_write_text(fifo, "x\n", key="--csv"), 30)
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert list(tmp_path.iterdir()) == [fifo]


def test_a_fifo_with_a_reader_receives_the_bytes(tmp_path):
    fifo = tmp_path / "out.csv"
    os.mkfifo(fifo)
    got: list[bytes] = []
    opened = threading.Event()

    def reader():  # open (so a reader is there), then read until the writer is done
        fd = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)
        opened.set()
        chunks: list[bytes] = []
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            select.select([fd], [], [], 1)
            try:
                data = os.read(fd, 1 << 16)
            except BlockingIOError:
                continue
            if data:
                chunks.append(data)
            elif chunks:  # end of file after the data: the writer closed
                break
            else:
                time.sleep(0.01)  # no writer yet
        os.close(fd)
        got.append(b"".join(chunks))

    t = threading.Thread(target=reader, daemon=True)
    t.start()
    assert opened.wait(10)
    text = "t_s,z1_m\n" + "0.1,0.2\n" * 20_000  # more than a pipe's buffer
    _bounded(lambda: atomic_write_text(fifo, text, key="--csv"), 30)
    t.join(10)
    assert got == [text.encode()]
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)


def test_a_socket_is_refused_and_left_as_it_is(tmp_path):
    path = tmp_path / "out.csv"
    s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        s.bind(str(path))
        with pytest.raises(OutputPathError, match="--csv: cannot write .*socket"):
            atomic_write_text(path, "x\n", key="--csv")
        assert stat.S_ISSOCK(os.lstat(path).st_mode)
    finally:
        s.close()


def test_a_symlink_loop_is_refused_not_replaced(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    a.symlink_to(b)
    b.symlink_to(a)
    with pytest.raises(OutputPathError, match="symlink loop"):
        atomic_write_text(a, "x\n", key="--csv")
    assert a.is_symlink() and b.is_symlink()


@pytest.mark.slow
def test_dash_is_stdout(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", *FAST, "--csv", "-"]) == 0
    out, err = capsys.readouterr()
    lines = out.splitlines()
    assert lines[0] == "t_s,z1_m,v1_m_per_s,z2_m,v2_m_per_s"
    assert len(lines) == 21
    assert "settling time" in err  # the summary moves to stderr: stdout is the CSV
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_dev_fd_1_writes_to_stdout_and_never_replaces_the_file_behind_it(tmp_path):
    """stdout redirected to a regular file, ``--csv /dev/fd/1``: the bytes go to that
    open file (the same inode, not a new one renamed over it)."""
    target = tmp_path / "stdout.txt"
    target.write_text("")
    inode = target.stat().st_ino
    with open(target, "w") as out:
        p = subprocess.run(
            [sys.executable, "-m", "cdpr_tmd", "simulate", *FAST, "--csv", "/dev/fd/1"],
            stdout=out, stderr=subprocess.PIPE, text=True, env=_env(), timeout=300,
        )  # fmt: skip
    assert p.returncode == 0, p.stderr
    assert target.stat().st_ino == inode
    assert target.read_text().startswith("t_s,z1_m")
    assert "settling time" in p.stderr
    assert os.path.islink("/dev/stdout") or not os.path.exists("/dev/stdout")


@pytest.mark.parametrize("option", ["--plot", "--csv"])
def test_an_empty_output_path_is_refused(capsys, option):
    assert main(["simulate", *FAST, option, ""]) == 2
    _one_error_line(capsys, f"{option}: ", "empty path")


def test_an_output_folder_is_refused_before_simulating(tmp_path, capsys, monkeypatch):
    import cdpr_tmd.numerics.engine as engine

    monkeypatch.setattr(engine, "simulate", lambda *a, **k: pytest.fail("simulated"))
    assert main(["simulate", "--csv", str(tmp_path)]) == 2
    _one_error_line(capsys, "--csv: ", "is a folder")


# -- 2. Input files: what they are, never blocking ------------------------------------------


def _inputs(tmp_path: Path) -> dict[str, tuple[Path, str]]:
    d = tmp_path / "a_dir"
    d.mkdir()
    fifo = tmp_path / "a_fifo"
    os.mkfifo(fifo)
    dangling = tmp_path / "dangling.toml"
    dangling.symlink_to(tmp_path / "gone.toml")
    out = {
        "directory": (d, "is a directory, not a regular file"),
        "fifo": (fifo, "is a FIFO (named pipe), not a regular file"),
        "dangling": (dangling, f"is a dangling symlink to {tmp_path / 'gone.toml'}"),
        "missing": (tmp_path / "none.toml", "does not exist"),
    }
    if os.path.exists("/dev/zero"):
        out["dev_zero"] = (Path("/dev/zero"), "is a character device, not a regular file")
    return out


@pytest.mark.parametrize("kind", ["directory", "fifo", "dangling", "missing", "dev_zero"])
def test_config_that_is_not_a_regular_file_says_what_it_is(tmp_path, capsys, kind):
    inputs = _inputs(tmp_path)
    if kind not in inputs:
        pytest.skip("no /dev/zero")
    path, says = inputs[kind]
    rc = _bounded(lambda: main(["simulate", str(path)]), 30, inputs["fifo"][0])
    assert rc == 2
    _one_error_line(capsys, "CONFIG: ", says)


@pytest.mark.parametrize("kind", ["directory", "fifo", "dangling", "dev_zero"])
def test_measured_csv_that_is_not_a_regular_file_says_what_it_is(tmp_path, capsys, kind):
    inputs = _inputs(tmp_path)
    if kind not in inputs:
        pytest.skip("no /dev/zero")
    path, says = inputs[kind]
    argv = ["calibrate", "--measured", str(path), "--out", str(tmp_path / "o"), "--quiet"]
    assert _bounded(lambda: main(argv), 60, inputs["fifo"][0]) == 2
    _one_error_line(capsys, "--measured: ", says)


@pytest.mark.parametrize("kind", ["directory", "fifo", "dangling"])
def test_plot_of_a_file_that_is_not_a_regular_file_says_what_it_is(tmp_path, capsys, kind):
    inputs = _inputs(tmp_path)
    path, says = inputs[kind]
    assert _bounded(lambda: main(["plot", str(path)]), 30, inputs["fifo"][0]) == 2
    _one_error_line(capsys, says)


def _subcommands() -> list[str]:
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    return sorted(sub.choices)


@pytest.mark.parametrize("command", _subcommands())
def test_every_command_refuses_a_fifo_config_without_blocking(tmp_path, capsys, command):
    fifo = tmp_path / "case.toml"
    os.mkfifo(fifo)
    argv = [command, str(fifo)] + ([] if command == "plot" else ["--quiet"])
    assert _bounded(lambda: main(argv), 30, fifo) == 2
    _one_error_line(capsys, "is a FIFO (named pipe), not a regular file")


def test_read_regular_file_bounds_a_regular_file(tmp_path):
    p = tmp_path / "x"
    p.write_bytes(b"a" * 11)
    assert fileio.read_regular_file(p, 11) == b"a" * 11
    with pytest.raises(fileio.InputFileError, match="larger than 10 bytes"):
        fileio.read_regular_file(p, 10)


def test_input_file_problem_follows_symlinks(tmp_path):
    real = tmp_path / "real.toml"
    real.write_text("")
    link = tmp_path / "link.toml"
    link.symlink_to(real)
    assert fileio.input_file_problem(link) is None
    to_dir = tmp_path / "to_dir"
    to_dir.symlink_to(tmp_path)
    assert fileio.input_file_problem(to_dir) == "is a directory, not a regular file"


# -- 3. Tracebacks on ordinary-looking input ---------------------------------------------


def test_config_file_with_an_integer_of_5000_digits(tmp_path, capsys):
    path = tmp_path / "big.toml"
    path.write_text("[tmd]\nmass = " + "1" * 5000 + "\n")
    with pytest.raises(ConfigError, match="CONFIG: .*integer of more than 4300 digits"):
        load_config(path)
    assert main(["simulate", str(path)]) == 2
    _one_error_line(capsys, "CONFIG: ", "digits")


@pytest.mark.parametrize(
    "value", ["1" * 5000, "[" + "1" * 5000 + "]", "1" * 4000], ids=["5000", "[5000]", "4000"]
)
def test_set_with_an_integer_of_thousands_of_digits(capsys, value):
    assert main(["linear", "--set", f"tmd.mass={value}"]) == 2
    line = _one_error_line(capsys, "tmd.mass: ", "digits")
    assert len(line) < 300  # the number is not echoed


@pytest.mark.parametrize(
    "key",
    ["tmd.².mass", "tmd.١.mass", "tmd." + "1" * 5000 + ".mass", "tmd.1" + "0" * 9 + ".mass"],
    ids=["superscript-2", "arabic-indic-1", "5000-digits", "1e9"],
)
def test_set_with_a_tmd_index_that_is_not_a_small_ascii_number(capsys, key):
    with pytest.raises(ConfigError) as info:
        load_config(None, [f"{key}=0.05"])
    assert len(str(info.value)) < 300
    assert main(["simulate", "--set", f"{key}=0.05"]) == 2
    _one_error_line(capsys, "tmd.")


def test_an_integer_key_out_of_range_is_not_echoed_whole():
    with pytest.raises(ConfigError, match=r"workspace.nx: .*got an integer of 4000 digits"):
        load_config(None, ["workspace.nx=" + "9" * 4000])


def test_a_sweep_that_cannot_fit_in_memory_is_refused_naming_the_grid_keys(capsys):
    sets = ["sweep.mass_step=1e-6", "sweep.mass_max=0.149999", "sweep.stiffness_step=0.00025",
            "limits.max_simulations=100000000000"]  # fmt: skip
    with pytest.raises(ConfigError, match="sweep.mass_step/sweep.stiffness_step: .*memory"):
        prepare(get_study("sweep"), load_config(None, sets))
    argv = ["sweep", "--quiet", "--out", "unused"]
    for s in sets:
        argv += ["--set", s]
    assert main(argv) == 2
    # the stated grid: 1..15 N/m on 0.00025 N/m
    _one_error_line(capsys, "100000 masses x 56001 stiffnesses", "GB")


def test_the_memory_check_scales_with_the_machine(monkeypatch):
    # Room for 2500 simulations.
    ws = get_study("workspace")
    monkeypatch.setattr(grids, "memory_bytes", lambda: 2500 * grids.BYTES_PER_SIMULATION)
    with pytest.raises(ConfigError, match="workspace.nx/workspace.ny: .*memory"):
        prepare(ws, load_config(None, ["workspace.nx=40", "workspace.ny=40"]))  # 3200
    prepare(ws, load_config(None, ["workspace.nx=30", "workspace.ny=30"]))  # 1800: fits
    monkeypatch.setattr(grids, "memory_bytes", lambda: None)  # unknown: not refused
    prepare(ws, load_config(None, ["workspace.nx=40", "workspace.ny=40"]))


def test_bytes_per_simulation_covers_the_runner_table():
    from cdpr_tmd.numerics.status import N_OUT

    assert grids.BYTES_PER_SIMULATION >= 2 * 8 * N_OUT


@pytest.mark.slow
@pytest.mark.parametrize("close", [">&-", ">&- 2>&-"])
def test_closed_stdout_exits_2_without_a_traceback(close):
    p = subprocess.run(
        ["sh", "-c", f'exec "$0" -m cdpr_tmd simulate {close}', sys.executable],
        stderr=subprocess.PIPE, text=True, env=_env(), timeout=300,
    )  # fmt: skip
    assert p.returncode == 2
    assert "Traceback" not in p.stderr and "Error" not in p.stderr
    if "2>&-" not in close:
        assert p.stderr.strip() == (
            "cdpr-tmd: error: standard output is closed; run with it open (e.g. >/dev/null "
            "to discard the summary)"
        )


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", ""],
        ["calibrate", "--measured", "", "--out", "o"],
        ["plot", ""],
        ["sweep", "--out", ""],
        ["linear", "--out", ""],
        ["optimize", "--out", ""],
    ],
)
def test_empty_paths_are_refused_for_every_option(tmp_path, capsys, monkeypatch, argv):
    monkeypatch.chdir(tmp_path)
    assert main([*argv, "--quiet"] if argv[0] != "plot" else argv) == 2
    _one_error_line(capsys)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("kind", ["fifo", "directory"])
def test_a_results_file_that_is_not_a_regular_file_is_refused_before_the_study(
    tmp_path, capsys, monkeypatch, kind
):
    from cdpr_tmd.studies import sweep as sweep_mod

    out = tmp_path / "out"
    out.mkdir()
    target = out / "sweep.nc"
    os.mkfifo(target) if kind == "fifo" else target.mkdir()
    monkeypatch.setattr(sweep_mod, "run_cases", lambda *a, **k: pytest.fail("ran the study"))
    argv = ["sweep", "--quiet", "--out", str(out), "--set", "sweep.mass_step=0.05"]
    assert _bounded(lambda: main([*argv, "--set", "sweep.stiffness_step=7"]), 60) == 2
    _one_error_line(capsys, str(target), "not a regular file", "left as it is")
    assert stat.S_ISFIFO(os.lstat(target).st_mode) if kind == "fifo" else target.is_dir()
