"""Safe file output: atomic writes, confinement of outputs to a chosen folder, and the
clean-up of temporary files a killed run left behind."""

from __future__ import annotations

import errno
import os
import re
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

from cdpr_tmd.errors import ConfigError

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


def atomic_write(
    path: str | Path, writer: Callable[[Path], None], *, key: str | None = None
) -> Path:
    """Write a file atomically: ``writer(tmp_path)`` fills a temporary file in the same
    folder, which then replaces ``path`` in one ``os.replace``.  A crash leaves the old
    file or none, never a partial one (a hidden ``.partial`` file a kill leaves behind
    is removed by :func:`remove_stale_partials`).

    Parameters
    ----------
    path : path
        The file to write.
    writer : callable
        ``writer(tmp_path)`` writes the content to ``tmp_path``.
    key : str, optional
        The option or setting the path came from (e.g. ``"--csv"``), named in errors.

    Raises
    ------
    OutputPathError
        If the file cannot be written (an :class:`OSError` anywhere on the way); the
        message names ``path`` and ``key``, never the temporary file.
    """
    path = Path(path)
    try:
        if path.is_dir():
            raise IsADirectoryError(errno.EISDIR, "is a folder, not a file", str(path))
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(
            prefix=partial_prefix(path.name), suffix=PARTIAL_SUFFIX, dir=path.parent
        )
    except IsADirectoryError:
        err = OutputPathError(key or str(path), f"{path} is a folder, not a file")
        raise err from None
    except OSError as exc:
        raise output_error(path, exc, key) from exc
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        # mkstemp creates the file private (0600); give it the usual mode (umask applied).
        os.chmod(tmp_path, 0o666 & ~_umask())
        writer(tmp_path)
        with open(tmp_path, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp_path, path)
    except OSError as exc:
        tmp_path.unlink(missing_ok=True)
        if isinstance(exc, OutputPathError):
            raise
        raise output_error(path, exc, key) from exc
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise
    return path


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
