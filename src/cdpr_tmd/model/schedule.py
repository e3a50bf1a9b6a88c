"""Pose-scheduled TMDs (``tmd.schedule = "FILE.csv"``, ``docs/adaptive.md``): a lookup
table of TMD values over a rectangular grid of poses, interpolated bilinearly at the
case's pose.

The file is a CSV with a header line naming its columns: ``x_m`` and ``y_m`` (the pose,
m), then one or more of ``stiffness_N_per_m`` (k_a), ``damping_N_s_per_m`` (b_a) and,
for an electromagnetic TMD, ``load_resistance_ohm`` (R_l).  Blank lines and lines
starting with ``#`` are skipped.  The rows cover every pose of the grid ``x_1 < ... <
x_nx`` by ``y_1 < ... < y_ny``, ordered ``y`` outer and ``x`` inner (each ``y`` block
lists every ``x`` in increasing order, as ``cdpr-tmd adaptive`` writes them): a missing
pose, an unsorted axis, a NaN or a value outside its key's range is a
:class:`~cdpr_tmd.errors.ConfigError` naming ``tmd.schedule``, the file and the line.

At a pose, each scheduled value is the bilinear interpolation of its four neighbours
(linear along an axis of one value); on a grid node it is the node's value exactly.
A pose outside the grid is refused (no extrapolation).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from pathlib import Path

import numpy as np

from cdpr_tmd.errors import ConfigError
from cdpr_tmd.fileio import read_csv_rows
from cdpr_tmd.model.loads import cached_read
from cdpr_tmd.model.params import PARAMETERS, TMD

KEY = "tmd.schedule"
#: The pose columns, then each value column with the TMD field and key it sets.
POSE_COLUMNS = ("x_m", "y_m")
VALUE_COLUMNS = {
    "stiffness_N_per_m": "stiffness",
    "damping_N_s_per_m": "damping",
    "load_resistance_ohm": "load_resistance",
}
#: Largest schedule file read, bytes; most rows.
MAX_SCHEDULE_BYTES = 16 << 20
MAX_SCHEDULE_ROWS = 1 << 20
#: A pose within this fraction of an axis' span (or of 1 m for an axis of one value)
#: beyond its end counts as on the end (rounding of the pose).
EDGE_TOLERANCE = 1e-9


@dataclasses.dataclass(frozen=True)
class Schedule:
    """A schedule as read: its axes and value tables.

    Attributes
    ----------
    path : str
        The file.
    xs, ys : ndarray, shape (nx,), (ny,)
        The grid's axes, m, strictly increasing.
    values : dict of str to ndarray, shape (ny, nx)
        TMD field name (``"stiffness"``, ``"damping"``, ``"load_resistance"``) to its
        values at the grid's poses (N/m, N s/m, ohm).
    digest : str
        SHA-256 of the axes and tables (a study key includes it).
    """

    path: str
    xs: np.ndarray
    ys: np.ndarray
    values: dict
    digest: str

    def at(self, x: float, y: float) -> dict[str, float]:
        """Every scheduled value at the pose ``(x, y)`` (m): field name -> value.

        Raises
        ------
        ConfigError
            Naming ``tmd.schedule`` when the pose lies outside the grid.
        """
        (i, tx), (j, ty) = _cell(self.xs, x, "x", self.path), _cell(self.ys, y, "y", self.path)
        out = {}
        for name, v in self.values.items():
            i1, j1 = min(i + 1, v.shape[1] - 1), min(j + 1, v.shape[0] - 1)
            low = (1.0 - tx) * v[j, i] + tx * v[j, i1]
            high = (1.0 - tx) * v[j1, i] + tx * v[j1, i1]
            out[name] = float((1.0 - ty) * low + ty * high)
        return out


def _cell(axis: np.ndarray, p: float, name: str, path: str) -> tuple[int, float]:
    """The cell index and the fraction within it of the coordinate ``p`` on ``axis``
    (0 and 1 exactly on the cell's nodes)."""
    lo, hi = float(axis[0]), float(axis[-1])
    tol = EDGE_TOLERANCE * ((hi - lo) if hi > lo else 1.0)
    if not lo - tol <= p <= hi + tol:
        raise ConfigError(
            KEY,
            f"{path}: the pose {name} = {p:g} m lies outside the schedule's {name} range "
            f"[{lo:g}, {hi:g}] m (a schedule is not extrapolated)",
        )
    if axis.size == 1:
        return 0, 0.0
    p = min(max(p, lo), hi)
    i = int(np.searchsorted(axis, p, side="right")) - 1
    i = min(max(i, 0), axis.size - 2)
    return i, (p - float(axis[i])) / (float(axis[i + 1]) - float(axis[i]))


def _line_error(path: str, line: int, what: str) -> ConfigError:
    return ConfigError(KEY, f"{path}, line {line}: {what}")


def read_schedule(path: str | Path) -> Schedule:
    """Read and check a schedule file (the module docstring's format).

    Raises
    ------
    ConfigError
        Naming ``tmd.schedule``, the file and the line.
    """
    name = str(path)
    header: list[str] | None = None
    rows: list[tuple[int, list[float]]] = []
    for number, fields in read_csv_rows(path, MAX_SCHEDULE_BYTES,
                                        lambda problem: ConfigError(KEY, name + problem)):  # fmt: skip
        line = ",".join(fields)
        if header is None:
            header = fields
            _check_header(name, number, header)
            continue
        if len(fields) != len(header):
            raise _line_error(name, number, f"needs {len(header)} fields ({', '.join(header)}), "
                              f"got {len(fields)}: {line!r}")  # fmt: skip
        try:
            vals = [float(c) for c in fields]
        except ValueError:
            raise _line_error(name, number, f"not a number: {line!r}") from None
        for col, v in zip(header, vals, strict=True):
            if not math.isfinite(v):
                raise _line_error(name, number, f"{col} must be finite, got {v!r}")
            if col in VALUE_COLUMNS:
                k = PARAMETERS[f"tmd.{VALUE_COLUMNS[col]}"]
                if k.out_of_range(v):
                    raise _line_error(name, number, f"{col} = {v!r} {k.unit}; "
                                      f"tmd.{VALUE_COLUMNS[col]} must be {k.allowed()}")  # fmt: skip
        if len(rows) >= MAX_SCHEDULE_ROWS:
            raise _line_error(name, number, f"more than {MAX_SCHEDULE_ROWS} rows")
        rows.append((number, vals))
    if header is None or not rows:
        raise ConfigError(KEY, f"{name}: no header line and rows ({', '.join(POSE_COLUMNS)}, "
                          f"then {' / '.join(VALUE_COLUMNS)})")  # fmt: skip
    return _grid(name, header, rows)


def _check_header(name: str, number: int, header: list[str]) -> None:
    if header[:2] != list(POSE_COLUMNS):
        raise _line_error(name, number, f"the header must start with x_m, y_m, got {header[:2]}")
    cols = header[2:]
    if not cols:
        raise _line_error(name, number, f"no value column; one or more of {list(VALUE_COLUMNS)}")
    for c in cols:
        if c not in VALUE_COLUMNS:
            raise _line_error(
                name, number,
                f"unknown column {c!r}: a schedule is for one TMD, with the columns "
                f"{list(VALUE_COLUMNS)}",
            )  # fmt: skip
    if len(set(cols)) != len(cols):
        raise _line_error(name, number, f"a column given twice: {cols}")


def _grid(name: str, header: list[str], rows: list[tuple[int, list[float]]]) -> Schedule:
    """The rows (y outer, x inner) as a full grid, or the line where they stop being one."""
    xs: list[float] = []
    for number, vals in rows:  # the first y block gives the x axis
        if vals[1] != rows[0][1][1]:
            break
        if xs and not vals[0] > xs[-1]:
            raise _line_error(name, number, f"x_m must increase within a y block (unsorted "
                              f"axis): {vals[0]!r} after {xs[-1]!r}")  # fmt: skip
        xs.append(vals[0])
    nx = len(xs)
    ys: list[float] = []
    for r, (number, vals) in enumerate(rows):
        i = r % nx
        if i == 0:
            if ys and not vals[1] > ys[-1]:
                raise _line_error(name, number, f"y_m must increase from block to block "
                                  f"(unsorted axis): {vals[1]!r} after {ys[-1]!r}")  # fmt: skip
            ys.append(vals[1])
        elif vals[1] != ys[-1]:
            raise _line_error(name, number, f"missing pose: the y = {ys[-1]!r} block needs "
                              f"x = {xs[i]!r} here ({nx} x values), got y = {vals[1]!r}")  # fmt: skip
        if vals[0] != xs[i]:
            raise _line_error(name, number, f"missing pose or unsorted axis: expected x = "
                              f"{xs[i]!r} (the x axis of the first block), got {vals[0]!r}")  # fmt: skip
    if len(rows) % nx:
        number = rows[-1][0]
        raise _line_error(name, number, f"missing pose: the last y block ends after "
                          f"{len(rows) % nx} of the {nx} x values")  # fmt: skip
    table = np.array([v for _, v in rows], dtype=float).reshape(len(ys), nx, len(header))
    h = hashlib.sha256()
    h.update(",".join(header).encode())
    h.update(np.ascontiguousarray(table).tobytes())
    values = {VALUE_COLUMNS[c]: table[:, :, 2 + q] for q, c in enumerate(header[2:])}
    for a in values.values():
        a.flags.writeable = False
    return Schedule(name, np.array(xs), np.array(ys), values, h.hexdigest())


_SCHEDULES: dict[tuple, Schedule] = {}


def load_schedule(path: str) -> Schedule:
    """:func:`read_schedule`, once per file version (path, size, modification time)."""
    return cached_read(path, read_schedule, _SCHEDULES)


def scheduled_tmd(tmd: TMD, x: float, y: float) -> TMD:
    """``tmd`` with its scheduled values at the pose ``(x, y)`` (m); ``tmd`` itself when
    it has no schedule (``tmd.schedule = ""``) or is disabled.

    Raises
    ------
    ConfigError
        Naming ``tmd.schedule``: a bad file, a pose outside it, or a
        ``load_resistance_ohm`` column for a TMD that is not electromagnetic.
    """
    if not tmd.schedule or not tmd.enabled:
        return tmd
    s = load_schedule(tmd.schedule)
    if "load_resistance" in s.values and tmd.kind != "electromagnetic":
        raise ConfigError(KEY, f"{s.path}: a load_resistance_ohm column needs tmd.kind = "
                          f'"electromagnetic", not "{tmd.kind}"')  # fmt: skip
    return dataclasses.replace(tmd, **s.at(x, y))


def schedule_digest(tmd: TMD) -> str:
    """The SHA-256 of ``tmd``'s schedule table ("" without one): a study key includes
    it, so that an edited schedule is never taken for the one a results file was
    made from."""
    return load_schedule(tmd.schedule).digest if tmd.schedule else ""


def schedule_csv(xs, ys, columns: dict[str, np.ndarray], comment: str = "") -> str:
    """The text of a schedule file over the grid ``xs`` x ``ys`` (m): ``columns`` maps
    a value column name (:data:`VALUE_COLUMNS`) to its values, shape (ny, nx).  Every
    number is written with ``repr`` (it reads back bit-identical)."""
    for c in columns:
        if c not in VALUE_COLUMNS:
            raise ValueError(f"unknown schedule column {c!r}")
    lines = [f"# {c}" for c in comment.splitlines()] if comment else []
    lines.append(",".join((*POSE_COLUMNS, *columns)))
    for j, y in enumerate(ys):
        for i, x in enumerate(xs):
            vals = [float(x), float(y), *(float(a[j, i]) for a in columns.values())]
            lines.append(",".join(repr(v) for v in vals))
    return "\n".join(lines) + "\n"


__all__ = [
    "POSE_COLUMNS",
    "VALUE_COLUMNS",
    "Schedule",
    "load_schedule",
    "read_schedule",
    "schedule_csv",
    "schedule_digest",
    "scheduled_tmd",
]
