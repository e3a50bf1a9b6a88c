"""The self-check: ``cdpr-tmd reproduce --check`` (docs/self_check.md).

Compares the headline numbers of a ``reproduce`` summary of the built-in configuration
with the stored references, ``cdpr_tmd/data/reference_results.json`` (shipped in the
package), each at its stated tolerance: a user's way to know that an install computes
what ours does.  ``tests/regression/test_report_numbers.py`` reads its expected values
from the same file, so each number is written once.

The file holds ``numbers``: one entry per number, ``name`` (its dotted path in the
summary, e.g. ``sweep.optimum_settling_time``), ``value``, ``unit``, ``tolerance``
(the name of one of the file's ``tolerances`` classes, each with ``rel`` and / or
``abs`` and ``why``; the class ``exact`` has neither: counts, flags and names must be
equal) and ``format`` (the digits the README and docs/guide.md print, a :func:`format` spec, or null).
A number is within tolerance when ``|got - value| <= max(abs, rel |value|)``; a list
is compared element by element.  All numbers are of reproduce's paper part, so the
check gives the same answer with or without ``--paper-only``.

Refresh the file (after a deliberate change of a number, e.g. of the model) with
``python -m cdpr_tmd.workflows.selfcheck --write`` (runs ``reproduce --paper-only`` of
the built-in configuration into a temporary folder, about a minute warm) or
``--write --summary FILE`` (from a saved ``cdpr-tmd reproduce --json`` summary): the
values are replaced, names, units, tolerances and formats kept, and each number whose
printed digits changed is listed (the lines of the README and docs/guide.md to update).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from cdpr_tmd.errors import CdprTmdError, ConfigError

#: The references, relative to the package (``src/cdpr_tmd/``).
REFERENCES = "data/reference_results.json"

_MISSING = object()


@dataclass(frozen=True)
class Reference:
    """One stored number: ``name`` (dotted path in reproduce's summary), ``value``
    (float, int, bool, str or list of floats), ``unit`` (SI, "" if none),
    ``tolerance`` (its class's name), ``rel`` / ``abs`` (the class's relative and
    absolute tolerances; both None: exact), ``format`` (the digits the README and docs/guide.md print, or None)."""

    name: str
    value: object
    unit: str
    tolerance: str
    rel: float | None
    abs: float | None
    format: str | None

    def allowed(self, expected: float) -> float:
        """The largest allowed ``|got - expected|`` (in the number's unit)."""
        return max(self.abs or 0.0, (self.rel or 0.0) * abs(expected))

    def tolerance_text(self) -> str:
        parts = ([f"rel {self.rel:g}"] if self.rel is not None else []) + (
            [f"abs {self.abs:g}"] if self.abs is not None else []
        )
        return " or ".join(parts) if parts else "exact"


@dataclass(frozen=True)
class Comparison:
    """One number checked: ``name``, ``expected``, ``got`` (None if the summary lacks
    it), ``unit``, ``tolerance`` (text: ``rel 1e-06``, ``abs 0.0001``, ``exact``),
    ``ok`` and ``note`` (why it is not, or "")."""

    name: str
    expected: object
    got: object
    unit: str
    tolerance: str
    ok: bool
    note: str = ""

    def to_dict(self) -> dict:
        return {"name": self.name, "expected": self.expected, "got": self.got,
                "unit": self.unit, "tolerance": self.tolerance, "ok": self.ok,
                "note": self.note}  # fmt: skip

    def line(self) -> str:
        """One line: status, name, expected, got, tolerance."""
        unit = f" {self.unit}" if self.unit else ""
        note = f" ({self.note})" if self.note else ""
        return (f"{'ok' if self.ok else 'MOVED':5s} {self.name}: expected "
                f"{_text(self.expected)}{unit}, got {_text(self.got)}{unit} "
                f"[{self.tolerance}]{note}")  # fmt: skip


def _text(v) -> str:
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, list):
        return "[" + ", ".join(_text(x) for x in v) + "]"
    return "missing" if v is None else str(v)


def references_path() -> Path:
    """The path of the shipped references file."""
    return Path(str(resources.files("cdpr_tmd").joinpath(REFERENCES)))


def read_references(path: str | Path | None = None) -> dict:
    """The references file as stored (``about``, ``tolerances``, ``numbers``)."""
    p = references_path() if path is None else Path(path)
    return json.loads(p.read_text(encoding="utf-8"))


def load_references(path: str | Path | None = None) -> list[Reference]:
    """The stored numbers (:class:`Reference`, in the file's order) of ``path``
    (default: the shipped file).

    Raises
    ------
    ConfigError
        Naming the entry, if one names an unknown tolerance class, repeats a name, or
        has a negative tolerance.
    """
    data = read_references(path)
    classes = data["tolerances"]
    for cls, t in classes.items():
        for k in ("rel", "abs"):
            if t.get(k) is not None and not t[k] >= 0:
                raise ConfigError(f"tolerances.{cls}.{k}", f"must be >= 0, got {t[k]}")
    out, seen = [], set()
    for n in data["numbers"]:
        if n["tolerance"] not in classes:
            raise ConfigError(
                n["name"], f"tolerance {n['tolerance']!r} is none of {sorted(classes)}"
            )
        if n["name"] in seen:
            raise ConfigError(n["name"], "is stored twice")
        seen.add(n["name"])
        t = classes[n["tolerance"]]
        out.append(Reference(name=n["name"], value=n["value"], unit=n.get("unit", ""),
                             tolerance=n["tolerance"], rel=t.get("rel"), abs=t.get("abs"),
                             format=n.get("format")))  # fmt: skip
    return out


def lookup(summary: dict, name: str):
    """The value at the dotted path ``name`` of ``summary`` (None if absent)."""
    v = summary
    for part in name.split("."):
        if not isinstance(v, dict) or part not in v:
            return None
        v = v[part]
    return v


def _is_number(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _close(ref: Reference, expected, got) -> str:
    """Why ``got`` is not within ``ref``'s tolerance of ``expected`` ("" if it is)."""
    if ref.rel is None and ref.abs is None or not _is_number(expected):
        same = (
            got == expected
            and type(got) is type(expected)
            or (_is_number(got) and _is_number(expected) and got == expected)
        )
        return "" if same else "differs"
    if not _is_number(got) or not math.isfinite(got):
        return f"not a finite number: {got!r}"
    d = abs(got - expected)
    return "" if d <= ref.allowed(expected) else f"off by {d:.3g}"


def compare(ref: Reference, got) -> Comparison:
    """``got`` (a value of the summary, None if absent) against ``ref``."""
    if got is None:
        note = "missing from the summary"
    elif isinstance(ref.value, list):
        if not isinstance(got, list | tuple) or len(got) != len(ref.value):
            note = f"not a list of {len(ref.value)}"
        else:
            notes = [_close(ref, e, g) for e, g in zip(ref.value, got, strict=True)]
            note = "; ".join(f"[{i}] {n}" for i, n in enumerate(notes) if n)
            got = list(got)
    else:
        note = _close(ref, ref.value, got)
    return Comparison(ref.name, ref.value, got, ref.unit, ref.tolerance_text(), not note, note)


def check_summary(
    summary: dict,
    references: Sequence[Reference] | None = None,
    *,
    names: Iterable[str] | None = None,
) -> list[Comparison]:
    """Compare ``summary`` (of :func:`~cdpr_tmd.workflows.paper.reproduce`, or any
    dict of the same shape) with ``references`` (default: the shipped ones), or only
    those in ``names`` (a name not stored is a ConfigError naming it).

    Returns
    -------
    list of Comparison
        One per number, in the file's order.
    """
    refs = list(load_references() if references is None else references)
    if names is not None:
        wanted = list(names)
        known = {r.name for r in refs}
        for n in wanted:
            if n not in known:
                raise ConfigError(n, "is not a stored reference number")
        refs = [r for r in refs if r.name in set(wanted)]
    return [compare(r, lookup(summary, r.name)) for r in refs]


def moved(comparisons: Iterable[Comparison]) -> list[str]:
    """The names of the numbers out of tolerance."""
    return [c.name for c in comparisons if not c.ok]


def check_result(comparisons: Sequence[Comparison]) -> dict:
    """JSON-ready: ``ok``, ``n_numbers``, ``moved`` (names), ``references`` (the
    file's name) and ``comparisons`` (:meth:`Comparison.to_dict` each)."""
    return {"ok": all(c.ok for c in comparisons), "n_numbers": len(comparisons),
            "moved": moved(comparisons), "references": f"cdpr_tmd/{REFERENCES}",
            "comparisons": [c.to_dict() for c in comparisons]}  # fmt: skip


def check_lines(comparisons: Sequence[Comparison]) -> list[str]:
    """The text of the check: one line per number, then the verdict."""
    bad = moved(comparisons)
    verdict = (f"self-check: all {len(comparisons)} numbers within tolerance of "
               f"cdpr_tmd/{REFERENCES}" if not bad else
               f"self-check: {len(bad)} of {len(comparisons)} numbers moved: "
               + ", ".join(bad))  # fmt: skip
    return [c.line() for c in comparisons] + [verdict]


def _flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def require_builtin(cfg: dict, key: str = "CONFIG") -> None:
    """Refuse a configuration other than the built-in one: the references are of the
    built-in configuration only.

    Raises
    ------
    ConfigError
        Naming ``key`` (``CONFIG`` or ``--set``) and the first keys that differ.
    """
    from cdpr_tmd.config import load_config

    a, b = _flat(cfg), _flat(load_config())
    diff = sorted(k for k in a.keys() | b.keys() if a.get(k, _MISSING) != b.get(k, _MISSING))
    if diff:
        shown = ", ".join(diff[:3]) + (f" and {len(diff) - 3} more" if len(diff) > 3 else "")
        raise ConfigError(
            key,
            f"reproduce --check compares with the references of the built-in configuration "
            f"only; this one differs in {shown} (run reproduce --check without CONFIG and "
            "--set, or reproduce without --check)",
        )


def refreshed(data: dict, summary: dict) -> tuple[dict, list[str]]:
    """``data`` (the references file, :func:`read_references`) with every value
    taken from ``summary``; and the lines saying which printed digits changed.

    Raises
    ------
    ConfigError
        Naming the number, if the summary lacks it.
    """
    new = json.loads(json.dumps(data))
    changes = []
    for n in new["numbers"]:
        got = lookup(summary, n["name"])
        if got is None:
            raise ConfigError(n["name"], "is missing from the summary")
        spec = n.get("format")
        if n["value"] is None:
            changes.append(f"{n['name']}: new, {_text(got)}")
        elif spec and format(got, spec) != format(n["value"], spec):
            changes.append(f"{n['name']}: {format(n['value'], spec)} -> {format(got, spec)}")
        elif not spec and got != n["value"]:
            changes.append(f"{n['name']}: {_text(n['value'])} -> {_text(got)}")
        n["value"] = got
    return new, changes


def write_references(summary: dict, path: str | Path | None = None) -> list[str]:
    """Refresh the references file ``path`` (default: the shipped one) from
    ``summary`` (see :func:`refreshed`); returns the changed printed digits."""
    from cdpr_tmd.fileio import atomic_write_text

    p = references_path() if path is None else Path(path)
    new, changes = refreshed(read_references(p), summary)
    atomic_write_text(p, json.dumps(new, indent=1) + "\n", key="--file")
    return changes


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m cdpr_tmd.workflows.selfcheck --write [--summary FILE] [--file PATH]``:
    refresh the references (module docstring); without ``--write``, check a saved
    summary (``--summary``) and print the comparison (exit 1 if a number moved); bad
    input (a summary that is not JSON or lacks a number, an unwritable file) exits 2
    with one line."""
    ap = argparse.ArgumentParser(prog="python -m cdpr_tmd.workflows.selfcheck")
    ap.add_argument("--write", action="store_true", help="refresh the references file")
    ap.add_argument("--summary", metavar="FILE", help="a saved `cdpr-tmd reproduce --json`")
    ap.add_argument("--file", metavar="PATH", default=None,
                    help=f"the references file (default: the package's {REFERENCES})")  # fmt: skip
    args = ap.parse_args(argv)
    try:
        return _main(args)
    except (CdprTmdError, OSError, ValueError) as exc:  # one line, no traceback
        print(f"selfcheck: error: {exc}", file=sys.stderr)
        return 2


def _main(args: argparse.Namespace) -> int:
    if args.summary is not None:
        try:
            summary = json.loads(Path(args.summary).read_text(encoding="utf-8"))
        except json.JSONDecodeError as exc:
            raise ConfigError("--summary", f"{args.summary} is not JSON ({exc})") from None
    else:
        import tempfile

        from cdpr_tmd.config import load_config
        from cdpr_tmd.workflows.paper import reproduce

        with tempfile.TemporaryDirectory() as tmp:
            summary = reproduce(load_config(), tmp, quiet=True, paper_only=True)
    if args.write:
        for line in write_references(summary, args.file) or ["no printed digit changed"]:
            print(line)
        return 0
    comparisons = check_summary(summary, load_references(args.file))
    print("\n".join(check_lines(comparisons)))
    return 1 if moved(comparisons) else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
