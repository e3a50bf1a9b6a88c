"""The package as a user installs it: ``python -m build`` gives an sdist and a wheel that
carry the generated kernels, the data files and the licence, and the wheel installed
into a fresh virtual environment (not editable) runs ``simulate`` and ``reproduce
--paper-only``, giving the numbers the source tree gives.

The venv sees this environment's site-packages (``--system-site-packages``) for the
dependencies, so nothing is downloaded but the build backend; the test checks that
``cdpr_tmd`` itself is imported from the venv, not from the source tree."""

from __future__ import annotations

import json
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path

import pytest

from cdpr_tmd import __version__
from cdpr_tmd.config import case_from_config, load_config
from cdpr_tmd.model.systems import systems
from cdpr_tmd.numerics.engine import simulate
from small_grids import SMALL_SWEEP, SMALL_WS

ROOT = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def dist(tmp_path_factory) -> Path:
    pytest.importorskip("build")
    out = tmp_path_factory.mktemp("dist")
    run = subprocess.run([sys.executable, "-m", "build", "--outdir", str(out), str(ROOT)],
                         capture_output=True, text=True, timeout=600)  # fmt: skip
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    return out


def _wheel(dist: Path) -> Path:
    (w,) = dist.glob(f"cdpr_tmd-{__version__}-*.whl")
    return w


def test_the_wheel_and_sdist_carry_the_kernels_data_and_licence(dist):
    names = set(zipfile.ZipFile(_wheel(dist)).namelist())
    kinds = sorted(systems())
    for kind in kinds:
        assert f"cdpr_tmd/numerics/generated/{kind}.py" in names, kind
    for data in ("paper.toml", "calibrated.toml", "eight_cable_em.toml", "reference_results.json"):
        assert f"cdpr_tmd/data/{data}" in names
    for page in ("index.html", "app.js", "app.css"):  # the explorer's page (no CDN)
        assert f"cdpr_tmd/explore/static/{page}" in names
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    assert not any("__pycache__" in n for n in names)
    (sdist,) = dist.glob(f"cdpr_tmd-{__version__}.tar.gz")
    with tarfile.open(sdist) as t:
        snames = {n.split("/", 1)[1] for n in t.getnames() if "/" in n}
    assert {"LICENSE", "README.md", "pyproject.toml"} <= snames
    assert all(f"src/cdpr_tmd/numerics/generated/{k}.py" in snames for k in kinds)


def test_the_installed_wheel_runs_simulate_and_reproduce(dist, tmp_path):
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", str(venv)],
                   check=True, timeout=300)  # fmt: skip
    bindir = venv / ("Scripts" if sys.platform == "win32" else "bin")
    py = bindir / "python"
    subprocess.run([str(py), "-m", "pip", "install", "-q", "--no-deps", str(_wheel(dist))],
                   check=True, timeout=300)  # fmt: skip
    here = tmp_path / "elsewhere"  # not the source tree: nothing imported from it
    here.mkdir()

    def cli(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([str(bindir / "cdpr-tmd"), *args], cwd=here, capture_output=True,
                              text=True, timeout=900)  # fmt: skip

    where = subprocess.run([str(py), "-c", "import cdpr_tmd; print(cdpr_tmd.__file__)"],
                           cwd=here, capture_output=True, text=True, check=True)  # fmt: skip
    assert Path(where.stdout.strip()).resolve().is_relative_to(venv.resolve())
    assert cli("--version").stdout.strip() == f"cdpr-tmd {__version__}"

    out = cli("simulate", "--json")
    assert out.returncode == 0, out.stderr
    assert (
        json.loads(out.stdout)["settling_time"]
        == simulate(case_from_config(load_config())).settling_time
    )

    sets = sum((["--set", s] for s in [*SMALL_SWEEP, *SMALL_WS]), [])
    out = cli("reproduce", "--paper-only", "--quiet", "--json", "--out", "r", *sets)
    assert out.returncode == 0, out.stderr[-3000:]
    s = json.loads(out.stdout)
    assert (here / "r" / "report.md").is_file() and (here / "r" / "sweep.nc").is_file()
    assert s["sweep"]["n_simulations"] > 1 and s["beyond"] is None
