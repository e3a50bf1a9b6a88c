"""Safe file output: atomic writes and confinement of outputs to a chosen folder."""

from __future__ import annotations

import errno
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

from cdpr_tmd.errors import ConfigError


def atomic_write(path: str | Path, writer: Callable[[Path], None]) -> Path:
    """Write a file atomically: ``writer(tmp_path)`` fills a temporary file in the same
    folder, which then replaces ``path`` in one ``os.replace``.  A crash leaves the old
    file or none, never a partial one.
    """
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(errno.EISDIR, "is a folder, not a file", str(path))
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".partial", dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        # mkstemp creates the file private (0600); give it the usual mode (umask applied).
        os.chmod(tmp_path, 0o666 & ~_umask())
        writer(tmp_path)
        with open(tmp_path, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp_path, path)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Atomically write UTF-8 text."""
    return atomic_write(path, lambda p: p.write_text(text, encoding="utf-8"))


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Atomically write bytes."""
    return atomic_write(path, lambda p: p.write_bytes(data))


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
