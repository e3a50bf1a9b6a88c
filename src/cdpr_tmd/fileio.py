"""Safe file input and output: atomic writes that never replace what is not a regular
file, bounded reads of regular input files that never wait, confinement of outputs to a
chosen folder, and the clean-up of temporary files a killed run left behind.

What :func:`atomic_write` does with the path it is given:

- missing, or a regular file: a temporary file in the same folder is filled and renamed
  over it (a crash leaves the old file or none); an existing file keeps its permission
  bits;
- a symlink to a regular file (or a dangling symlink): the link's target is written
  atomically in the target's folder, and the link is kept;
- ``-``, or a path that is the same file as standard output or standard error (such as
  ``/dev/stdout``, ``/dev/fd/1``, or the file stdout is redirected to): the bytes are
  written to that stream, nothing is renamed;
- a character device (``/dev/null``, a terminal) or a FIFO with a reader, directly or
  through a symlink: the bytes are written through to it (opened without blocking: a
  FIFO with no reader is refused);
- a directory, a block device, a socket, or a symlink to one: refused with an
  :class:`OutputPathError` naming the option.

So a device, a FIFO or a symlink is never renamed over or replaced by a regular file.

:func:`read_regular_file` reads an input file (a configuration, a measured CSV) only if
it is a regular file, at most a given number of bytes, and never blocks: a directory,
a FIFO, a device (``/dev/zero``), a socket and a dangling symlink are refused with a
message saying what the path is (:func:`input_file_problem`).
"""

from __future__ import annotations

import errno
import fcntl
import os
import re
import shutil
import stat
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

from cdpr_tmd.errors import CdprTmdError, ConfigError

#: Temporary files of :func:`atomic_write` are ``.<name>.<pid>.<random>.partial``.
PARTIAL_SUFFIX = ".partial"
_PARTIAL_RE = re.compile(r"^\..+\.(?P<pid>\d+)\.[A-Za-z0-9_]+\.partial$")


def partial_prefix(name: str) -> str:
    """The name prefix of this process's temporary stand-ins for ``name``: with the
    suffix ``.partial``, :func:`remove_stale_partials` knows them (and whether their
    process is still alive)."""
    return f".{name}.{os.getpid()}."


class OutputPathError(ConfigError, OSError):
    """An output file cannot be written (its folder is a file, is read-only, the disk is
    full...).  The message names the file the caller asked for (and the option, if
    given), never the temporary file; it is an :class:`OSError` too, for callers that
    catch those."""


def _reason(path: Path, exc: OSError) -> str:
    """What went wrong writing ``path``, in the user's terms."""
    for anc in path.parents:
        if anc.exists() or anc.is_symlink():
            if not anc.is_dir():
                return f"{anc} is a file, not a folder"
            break
    if isinstance(exc, PermissionError):
        return f"permission denied (is the folder {path.parent} writable?)"
    if exc.errno == errno.ENOSPC:
        return "no space left on the device"
    if exc.errno == errno.EROFS:
        return "the file system is read-only"
    return exc.strerror or type(exc).__name__


def output_error(path: str | Path, exc: OSError, key: str | None = None) -> OutputPathError:
    """An :class:`OutputPathError` for a failed write of ``path`` (the path the caller
    gave), naming ``key`` (e.g. ``"--csv"``) if given, else the path itself."""
    path = Path(path)
    why = _reason(path, exc)
    if key is None:
        return OutputPathError(str(path), f"cannot write this file: {why}")
    return OutputPathError(key, f"cannot write {path}: {why}")


def file_kind(mode: int) -> str:
    """What a file of ``st_mode`` ``mode`` is, in words (``"regular file"``,
    ``"directory"``, ``"FIFO (named pipe)"``, ``"character device"``...)."""
    for test, name in (
        (stat.S_ISREG, "regular file"),
        (stat.S_ISDIR, "directory"),
        (stat.S_ISFIFO, "FIFO (named pipe)"),
        (stat.S_ISCHR, "character device"),
        (stat.S_ISBLK, "block device"),
        (stat.S_ISSOCK, "socket"),
        (stat.S_ISLNK, "symlink"),
    ):
        if test(mode):
            return name
    return "special file"


class InputFileError(CdprTmdError):
    """An input file cannot be read; the message is the reason, worded to follow the
    path (``"is a directory, not a regular file"``): callers put it in their own error
    naming the option or key."""


def input_file_problem(path: str | Path) -> str | None:
    """Why ``path`` cannot be read as an input file, or None if it is a regular file
    (directly or through symlinks).  Only ``stat`` calls: nothing is opened.

    The reason follows the path in a sentence: ``"does not exist"``, ``"is a directory,
    not a regular file"``, ``"is a FIFO (named pipe), not a regular file"``, ``"is a
    dangling symlink to <target>"``, ``"cannot be read: <why>"``.
    """
    if str(path) == "":
        return "is an empty path"
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return "does not exist"
    except NotADirectoryError:
        return "does not exist (a part of its path is a file, not a folder)"
    except OSError as exc:
        return f"cannot be read: {exc.strerror or exc}"
    if stat.S_ISLNK(st.st_mode):
        try:
            st = os.stat(path)
        except FileNotFoundError:
            return f"is a dangling symlink to {os.readlink(path)} (which does not exist)"
        except OSError as exc:
            return f"is a symlink that cannot be followed: {exc.strerror or exc}"
    if stat.S_ISREG(st.st_mode):
        return None
    if stat.S_ISDIR(st.st_mode):
        return "is a directory, not a regular file"
    return (
        f"is a {file_kind(st.st_mode)}, not a regular file (only regular files are read, "
        "so that a run never waits on a pipe or reads a device without end)"
    )


def read_regular_file(path: str | Path, max_bytes: int) -> bytes:
    """The content of the regular file ``path``, refused if it is anything else or is
    larger than ``max_bytes`` bytes.  Never blocks: the path is checked with ``stat``
    before it is opened, opened non-blocking and checked again on the open descriptor
    (a file swapped for a FIFO in between is refused too).

    Raises
    ------
    InputFileError
        With the reason (:func:`input_file_problem`, or the size limit), worded to
        follow the path.
    """
    problem = input_file_problem(path)
    if problem is not None:
        raise InputFileError(problem)
    too_big = f"is larger than {max_bytes} bytes, the limit for this file"
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY)
    except OSError as exc:
        raise InputFileError(f"cannot be read: {exc.strerror or exc}") from None
    with os.fdopen(fd, "rb") as fh:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise InputFileError(f"is a {file_kind(st.st_mode)}, not a regular file")
        if st.st_size > max_bytes:
            raise InputFileError(too_big)
        try:
            data = fh.read(max_bytes + 1)
        except OSError as exc:
            raise InputFileError(f"cannot be read: {exc.strerror or exc}") from None
    if len(data) > max_bytes:
        raise InputFileError(too_big)
    return data


def read_csv_rows(
    path: str | Path, max_bytes: int, fail: Callable[[str], Exception]
) -> list[tuple[int, list[str]]]:
    """The data lines of a small CSV text file, each as (its line number as the file
    numbers it, counting comments and blank lines; its fields, stripped): the one
    reading every CSV input shares (a measured response, a load's record, a TMD
    schedule), each reader then checking the rows against its own format.

    The file is read by :func:`read_regular_file` (a regular file of at most
    ``max_bytes`` bytes), decoded as UTF-8 (a byte-order mark is dropped) and split by
    the :mod:`csv` module (so a quoted field may hold a comma); blank lines and lines
    whose first non-blank character is ``#`` are skipped.

    Parameters
    ----------
    fail : callable
        ``fail(problem) -> Exception``: the error to raise, from the problem worded to
        follow the file's name (e.g. ``"is a directory, not a regular file"``,
        ``": not UTF-8 text (...)"``); the caller names the file and its key.
    """
    import csv

    try:
        data = read_regular_file(path, max_bytes)
    except InputFileError as exc:
        raise fail(f" {exc}") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise fail(f": not UTF-8 text ({exc.reason})") from None
    rows = []
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        fields = [c.strip() for c in next(csv.reader([line]), [])]
        if any(fields):
            rows.append((number, fields))
    return rows


def check_path_given(path: str | Path | None, key: str) -> None:
    """Refuse an empty path given for option ``key`` (``--plot ''``): a ConfigError
    naming it, instead of the option being silently ignored."""
    if path is not None and not str(path).strip():
        raise ConfigError(key, "is an empty path: give a file name (or leave the option out)")


def _stat(path: Path, key: str | None) -> os.stat_result | None:
    """``os.stat(path)`` (through symlinks), None if there is nothing there (yet); a
    symlink loop is refused (it would be replaced)."""
    try:
        return os.stat(path)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise OutputPathError(
                key or str(path), f"cannot write {path}: it is a symlink loop"
            ) from None
        return None


def _refusal(path: Path, st: os.stat_result, key: str | None) -> OutputPathError | None:
    """The error for an existing output path that is neither a regular file, a
    character device nor a FIFO (``st``: its ``os.stat``), else None."""
    if stat.S_ISDIR(st.st_mode):
        return OutputPathError(key or str(path), f"{path} is a folder, not a file")
    if not (stat.S_ISREG(st.st_mode) or stat.S_ISCHR(st.st_mode) or stat.S_ISFIFO(st.st_mode)):
        return OutputPathError(
            key or str(path),
            f"cannot write {path}: it is a {file_kind(st.st_mode)}, not a regular file "
            "(it is left as it is)",
        )
    return None


def check_output_file(path: str | Path, key: str) -> Path:
    """Refuse, before any work, an output file path :func:`atomic_write` would refuse:
    empty, a folder, a block device, a socket, a symlink loop (``-`` with standard
    output closed too).  Creates and opens nothing; a FIFO's reader is only known when
    the file is written.

    Raises
    ------
    ConfigError
        Naming ``key`` (e.g. ``"--csv"``) and the path.
    """
    check_path_given(path, key)
    p = Path(path)
    if str(p) == "-":
        if sys.stdout is None:
            raise OutputPathError(key, "standard output is closed: nothing can be written")
        return p
    st = _stat(p, key)
    if st is not None and _std_stream(p, st) is None:
        refused = _refusal(p, st, key)
        if refused is not None:
            raise refused
    return p


def check_regular_or_absent(path: str | Path, key: str | None = None) -> None:
    """Refuse, before a study computes it, a results file path that exists (through
    symlinks) and is not a regular file: a directory, a FIFO, a device, a socket.  A
    study's results file is read back and reused, so it must be a regular file; it is
    left as it is.

    Raises
    ------
    OutputPathError
        Naming ``key`` (or the path) and what the path is.
    """
    try:
        st = os.stat(path)
    except OSError:
        return
    if not stat.S_ISREG(st.st_mode):
        raise OutputPathError(
            key or str(path),
            f"{path} is a {file_kind(st.st_mode)}, not a regular file: a results file "
            "must be one (it is left as it is)",
        )


def names_stdout(path: str | Path | None) -> bool:
    """Whether :func:`atomic_write` would write ``path`` to standard output as a data
    stream: ``-``, or ``/dev/stdout`` (or another name of the same file) when stdout is
    a pipe or a file.  False when stdout is a terminal or ``/dev/null`` (a character
    device: nothing is gained by moving other output off it)."""
    if path is None or str(path) == "":
        return False
    p = Path(path)
    if str(p) == "-":
        return True
    try:
        st = os.stat(p)
    except OSError:
        return False
    if stat.S_ISCHR(st.st_mode) or sys.stdout is None:
        return False
    return _std_stream(p, st) is sys.stdout


def _std_stream(path: Path, st: os.stat_result | None):
    """Standard output or error if ``path`` is ``-`` (stdout) or the same file as one
    of them (``/dev/stdout``, ``/dev/fd/2``...), else None."""
    if str(path) == "-":
        return sys.stdout
    if st is None:
        return None
    for stream in (sys.stdout, sys.stderr):
        try:
            if stream is not None and os.path.samestat(st, os.fstat(stream.fileno())):
                return stream
        except (OSError, ValueError, AttributeError):  # closed, or no descriptor behind it
            continue
    return None


def _write_to(fh, writer: Callable[[Path], None], name: str) -> None:
    """Let ``writer`` fill a temporary file (in the system's temporary folder, never
    the user's) and copy its bytes to the open binary file ``fh``."""
    with tempfile.TemporaryDirectory(prefix="cdpr-tmd-") as d:
        tmp = Path(d) / (name or "out")
        writer(tmp)
        with open(tmp, "rb") as src:
            shutil.copyfileobj(src, fh, 1 << 20)
    fh.flush()


def _write_stream(stream, writer: Callable[[Path], None], name: str) -> None:
    stream.flush()
    buf = getattr(stream, "buffer", None)
    if buf is not None:
        _write_to(buf, writer, name)
        return
    import io

    data = io.BytesIO()
    _write_to(data, writer, name)
    stream.write(data.getvalue().decode("utf-8", errors="replace"))
    stream.flush()


def _write_through(path: Path, writer: Callable[[Path], None], key: str | None) -> bool:
    """Write through to the character device or FIFO ``path``; False if, once opened,
    it turned out to be a regular file (then the caller writes it atomically)."""
    try:
        fd = os.open(path, os.O_WRONLY | os.O_NONBLOCK | os.O_NOCTTY)
    except OSError as exc:
        if exc.errno == errno.ENXIO:
            why = "it is a FIFO (named pipe) with no reader; nothing was written"
            raise OutputPathError(key or str(path), f"cannot write {path}: {why}") from None
        raise output_error(path, exc, key) from exc
    with os.fdopen(fd, "wb") as fh:
        mode = os.fstat(fd).st_mode
        if stat.S_ISREG(mode):
            return False
        flags = fcntl.fcntl(fd, fcntl.F_GETFL)
        fcntl.fcntl(fd, fcntl.F_SETFL, flags & ~os.O_NONBLOCK)  # a slow reader: wait
        _write_to(fh, writer, path.name)
    return True


def atomic_write(
    path: str | Path, writer: Callable[[Path], None], *, key: str | None = None
) -> Path:
    """Write a file atomically: ``writer(tmp_path)`` fills a temporary file in the same
    folder, which then replaces ``path`` in one ``os.replace``.  A crash leaves the old
    file or none, never a partial one (a hidden ``.partial`` file a kill leaves behind
    is removed by :func:`remove_stale_partials`).

    Only a missing path or a regular file is replaced; a symlink is kept (its target
    is written), stdout / stderr / a character device / a FIFO are written through,
    and a directory, block device or socket is refused: see the module docstring.

    Parameters
    ----------
    path : path
        The file to write (``-``: standard output).
    writer : callable
        ``writer(tmp_path)`` writes the content to ``tmp_path``.
    key : str, optional
        The option or setting the path came from (e.g. ``"--csv"``), named in errors.

    Returns
    -------
    Path
        ``path`` as given.

    Raises
    ------
    OutputPathError
        If the file cannot be written (an :class:`OSError` anywhere on the way), is
        empty, or is a directory, block device or socket; the message names ``path``
        and ``key``, never the temporary file.
    """
    if str(path) == "":
        raise OutputPathError(key or "path", "is an empty path: give a file name")
    path = Path(path)
    st = _stat(path, key)
    stream = _std_stream(path, st)
    if str(path) == "-" and stream is None:
        raise OutputPathError(key or "-", "standard output is closed: nothing can be written")
    if stream is not None:
        try:
            _write_stream(stream, writer, path.name)
        except BrokenPipeError:
            raise
        except OSError as exc:
            raise output_error(path, exc, key) from exc
        return path
    target, mode = path, None
    if os.path.islink(path):
        target = Path(os.path.realpath(path))  # keep the link, write what it points to
    if st is not None:
        refused = _refusal(path, st, key)
        if refused is not None:
            raise refused
        if stat.S_ISCHR(st.st_mode) or stat.S_ISFIFO(st.st_mode):
            if _write_through(path, writer, key):
                return path
        mode = stat.S_IMODE(st.st_mode)
    _replace(path, target, writer, key, mode, make_parents=target == path)
    return path


def _replace(
    path: Path,
    target: Path,
    writer: Callable[[Path], None],
    key: str | None,
    mode: int | None,
    *,
    make_parents: bool,
) -> None:
    """Fill a temporary file beside ``target`` and rename it over ``target`` (errors
    name ``path``, the name the user gave); ``mode``: the permission bits to keep
    (None: the usual ``0o666`` less the umask)."""
    try:
        if make_parents:
            target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(
            prefix=partial_prefix(target.name), suffix=PARTIAL_SUFFIX, dir=target.parent
        )
    except OSError as exc:
        raise output_error(path, exc, key) from exc
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        # mkstemp creates the file private (0600); give it the usual mode (umask applied).
        os.chmod(tmp_path, 0o666 & ~_umask() if mode is None else mode)
        writer(tmp_path)
        with open(tmp_path, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp_path, target)
    except OSError as exc:
        tmp_path.unlink(missing_ok=True)
        if isinstance(exc, OutputPathError):
            raise
        raise output_error(path, exc, key) from exc
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise


def make_folder(path: str | Path, *, key: str | None = None) -> Path:
    """Create the folder ``path`` (and its parents) if missing.

    Raises
    ------
    OutputPathError
        If it cannot be created (a parent is a file, no permission...); the message
        names ``path`` as given (and ``key``, e.g. ``"--out"``, if given).
    """
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        why = f"{path} is a file, not a folder" if path.is_file() else _reason(path, exc)
        if key is None:
            raise OutputPathError(str(path), f"cannot create this folder: {why}") from exc
        raise OutputPathError(key, f"cannot create the folder {path}: {why}") from exc
    return path


def writable_folder(path: str | Path, *, key: str | None = None) -> Path:
    """Create the folder ``path`` if missing (:func:`make_folder`) and check that files
    can be created in it, by creating and removing a hidden ``.partial`` file.

    Raises
    ------
    OutputPathError
        If the folder cannot be created or written into; the message names ``path``
        as given (and ``key`` if given), not the probe file.
    """
    path = make_folder(path, key=key)
    try:
        fd, probe = tempfile.mkstemp(
            prefix=partial_prefix("write-probe"), suffix=PARTIAL_SUFFIX, dir=path
        )
    except OSError as exc:
        why = _reason(path / "x", exc)
        if key is None:
            raise OutputPathError(str(path), f"cannot write into this folder: {why}") from exc
        raise OutputPathError(key, f"cannot write into the folder {path}: {why}") from exc
    os.close(fd)
    os.unlink(probe)
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: str | Path, text: str, *, key: str | None = None) -> Path:
    """Atomically write UTF-8 text (``key``: see :func:`atomic_write`)."""
    return atomic_write(path, lambda p: p.write_text(text, encoding="utf-8"), key=key)


def atomic_write_bytes(path: str | Path, data: bytes, *, key: str | None = None) -> Path:
    """Atomically write bytes (``key``: see :func:`atomic_write`)."""
    return atomic_write(path, lambda p: p.write_bytes(data), key=key)


def _pid_alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # e.g. EPERM: the process exists but is not ours
        return True
    return True


def remove_stale_partials(folder: str | Path) -> list[Path]:
    """Remove the hidden ``.partial`` files (and folders) of :func:`atomic_write` and
    :func:`partial_prefix` in ``folder`` (not recursively) whose process is gone
    (killed); those of a live process on this machine are kept.  Returns the removed
    paths; a missing folder removes none."""
    folder = Path(folder)
    removed: list[Path] = []
    try:
        entries = list(folder.iterdir())
    except OSError:
        return removed
    for p in entries:
        if not (p.name.startswith(".") and p.name.endswith(PARTIAL_SUFFIX)):
            continue
        m = _PARTIAL_RE.match(p.name)
        if m is not None and _pid_alive(int(m["pid"])):
            continue
        try:
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p)
            else:
                p.unlink()
            removed.append(p)
        except OSError:
            pass
    return removed


def confined(out_dir: str | Path, name: str | Path, key: str = "--out") -> Path:
    """``out_dir / name``, refused if it resolves outside ``out_dir``.

    Raises
    ------
    ConfigError
        If the path escapes the output folder (``..``, an absolute path, a symlink).
    """
    root = Path(out_dir).resolve()
    target = (root / name).resolve()
    if target != root and root not in target.parents:
        raise ConfigError(key, f"output path {name} lies outside the output folder {root}")
    return target
