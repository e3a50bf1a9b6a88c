"""Results files: self-describing NetCDF-4 (h5netcdf) datasets with provenance.

Every file carries the attributes ``cdpr_tmd_format`` (``FORMAT``), ``study``
(``"sweep"``, ``"workspace"``, ``"responses"`` or ``"model_curves"``),
``study_key`` (hash of the inputs), ``config_toml`` (the full resolved
configuration), ``package_version``, ``git_revision`` (where known) and
``created`` (UTC, ISO 8601; the time the study was first started, kept across
resumes).  Files are written atomically.  A resumed study's file equals an
uninterrupted run's in every variable, coordinate and attribute except ``created``
(and ``git_revision`` if the code changed in between, which also changes the study key).
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import xarray as xr

from cdpr_tmd import __version__
from cdpr_tmd.errors import ResultsFileError
from cdpr_tmd.fileio import atomic_write

FORMAT = "cdpr-tmd-results/1"
STUDIES = ("sweep", "workspace", "responses", "model_curves")
ENGINE = "h5netcdf"


def git_revision() -> str:
    """The git commit of the package source, or ``"unknown"``."""
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=here,
            capture_output=True,
            text=True,
            timeout=5,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    rev = out.stdout.strip()
    if out.returncode != 0 or not rev:
        return "unknown"
    try:
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=here,
            capture_output=True,
            text=True,
            timeout=5,
            check=False,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        dirty = ""
    return rev + ("-dirty" if dirty else "")


def provenance(study: str, key: str, config_toml: str, created: str) -> dict[str, str]:
    """The provenance attributes every results file carries."""
    if study not in STUDIES:
        raise ValueError(f"unknown study {study!r}")
    return {
        "cdpr_tmd_format": FORMAT,
        "study": study,
        "study_key": key,
        "config_toml": config_toml,
        "package_version": __version__,
        "git_revision": git_revision(),
        "created": created,
        "units": "SI (m, kg, s, N)",
    }


def write_dataset(ds: xr.Dataset, path: str | Path) -> Path:
    """Write ``ds`` to NetCDF-4 at ``path`` atomically."""
    return atomic_write(path, lambda p: ds.to_netcdf(p, engine=ENGINE))


def open_results(path: str | Path, study: str | None = None) -> xr.Dataset:
    """Open (and load) a cdpr-tmd results file, checking that it is one.

    Raises
    ------
    ResultsFileError
        If the file is missing, unreadable, corrupted, not a cdpr-tmd file, or of
        another study than ``study``.
    """
    p = Path(path)
    if not p.is_file():
        raise ResultsFileError(f"{p}: no such results file")
    try:
        with xr.open_dataset(p, engine=ENGINE) as ds:
            ds = ds.load()
    except Exception as exc:  # h5py/xarray raise many kinds for a bad file
        raise ResultsFileError(f"{p}: not a readable NetCDF-4 results file ({exc})") from None
    if ds.attrs.get("cdpr_tmd_format") != FORMAT:
        raise ResultsFileError(
            f"{p}: not a cdpr-tmd results file (attribute cdpr_tmd_format is "
            f"{ds.attrs.get('cdpr_tmd_format')!r}, expected {FORMAT!r})"
        )
    if ds.attrs.get("study") not in STUDIES:
        raise ResultsFileError(f"{p}: unknown study {ds.attrs.get('study')!r}")
    if study is not None and ds.attrs["study"] != study:
        raise ResultsFileError(f"{p}: holds a {ds.attrs['study']} study, expected {study}")
    return ds


def reusable(path: str | Path, key: str) -> xr.Dataset | None:
    """The finished results at ``path`` if they were made from the same inputs (key)."""
    p = Path(path)
    if not p.is_file():
        return None
    try:
        ds = open_results(p)
    except ResultsFileError:
        return None
    return ds if ds.attrs.get("study_key") == key else None
