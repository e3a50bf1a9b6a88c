"""The explorer in a real browser: headless Chromium (Debian's ``chromium`` package)
driven by Playwright for Python through ``executable_path`` (no browser download).

Skipped, saying why, when Playwright or Chromium is missing; ``.ci/run`` installs both.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

CHROMIUM = os.environ.get("CDPR_TMD_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
SRC = Path(__file__).resolve().parents[2] / "src"

try:
    from playwright.sync_api import sync_playwright
except ImportError:  # pragma: no cover - depends on the machine
    sync_playwright = None

if sync_playwright is None:
    pytest.skip("playwright is not installed (pip install playwright)", allow_module_level=True)
if not Path(CHROMIUM).exists():
    pytest.skip(
        f"no Chromium at {CHROMIUM} (apt-get install chromium; never `playwright install`)",
        allow_module_level=True,
    )


def cli(*args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(SRC))
    return subprocess.run(
        [sys.executable, "-m", "cdpr_tmd", *args], capture_output=True, text=True, env=env,
        timeout=600,
    )  # fmt: skip


class Served:
    def __init__(self, url: str):
        self.url = url


@pytest.fixture(scope="module")
def server():
    """``cdpr-tmd explore --port 0`` in its own process (its own threading layer)."""
    env = dict(os.environ, PYTHONPATH=str(SRC))
    proc = subprocess.Popen(
        [sys.executable, "-m", "cdpr_tmd", "explore", "--port", "0"],
        stderr=subprocess.PIPE, text=True, env=env,
    )  # fmt: skip
    line = proc.stderr.readline()
    assert "serving on http://127.0.0.1:" in line, line
    drain = threading.Thread(target=proc.stderr.read, daemon=True)
    drain.start()
    yield Served(line.split("serving on ", 1)[1].split()[0])
    proc.terminate()
    proc.wait(timeout=30)
    drain.join(timeout=10)
    proc.stderr.close()


@pytest.fixture(scope="module")
def browser():
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        yield b
        b.close()


@pytest.fixture
def page(browser, server):
    pg = browser.new_page(accept_downloads=True)
    pg.console_errors = []
    pg.on("console", lambda m: m.type == "error" and pg.console_errors.append(m.text))
    pg.on("pageerror", lambda e: pg.console_errors.append(str(e)))
    pg.goto(server.url)
    pg.wait_for_selector('body[data-updates="1"]', timeout=120_000)
    yield pg
    pg.close()


def change(page, key: str, value: str) -> float:
    """Type ``value`` into the control ``key``; returns the wall time (s) until the page
    has shown the answer."""
    n = int(page.get_attribute("body", "data-updates"))
    t0 = time.perf_counter()
    page.fill(f'[name="{key}"]', value)
    page.dispatch_event(f'[name="{key}"]', "change")
    wait_for_update(page, n)
    return time.perf_counter() - t0


def wait_for_update(page, n: int) -> None:
    """Wait until the page has answered at least once more than ``n`` times and is idle
    (typing and the change event may each start an update: the count can pass n + 1)."""
    page.wait_for_function(
        "n => Number(document.body.dataset.updates) > n && document.body.dataset.busy === '0'",
        arg=n, timeout=120_000,
    )  # fmt: skip


def test_page_loads_without_console_errors_and_maps_finish(page):
    for key in ("tmd.mass", "tmd.stiffness", "tmd.damping", "pose.x", "pose.y",
                "excitation.impulse", "robot.pretension", "settling.band", "tmd.kind",
                "excitation.kind"):  # fmt: skip
        assert page.query_selector(f'[name="{key}"]') is not None, key
    for out in ("settling_time", "peak", "stroke"):
        float(page.inner_text(f'[data-out="{out}"]'))  # an SI number as text
    # The background maps finish (the workspace map compiles the off-centre kernels).
    page.wait_for_selector('body[data-map-settling="done"]', timeout=600_000)
    page.wait_for_selector('body[data-map-workspace="done"]', timeout=600_000)
    assert page.console_errors == []


def test_stiffness_matches_simulate_json(page):
    wall = change(page, "tmd.stiffness", "20.5")
    shown = float(page.inner_text('[data-out="settling_time"]'))
    ref = json.loads(cli("simulate", "--json", "--set", "tmd.stiffness=20.5").stdout)
    assert abs(shown - ref["settling_time"]) <= 1e-9 * abs(ref["settling_time"])
    assert float(page.inner_text('[data-out="peak"]')) == pytest.approx(ref["peak"], rel=1e-9)
    # Warm update times: the page's own measure (request to answer) and the wall time
    # (with Playwright's typing), each change made once the maps of the last are done.
    walls, pages = [], []
    for k in ("21", "22", "23", "20.5", "21.5"):
        page.wait_for_selector('body[data-map-settling="done"][data-map-workspace="done"]',
                               timeout=600_000)  # fmt: skip
        walls.append(change(page, "tmd.stiffness", k))
        pages.append(float(page.get_attribute("body", "data-update-ms")))
    print(f"\nexplorer update after a change: first {wall * 1e3:.1f} ms; then (ms, page): "
          f"{sorted(round(p, 1) for p in pages)}, median {sorted(pages)[2]:.1f}; wall with "
          f"typing: median {sorted(walls)[2] * 1e3:.1f}")  # fmt: skip
    assert page.console_errors == []


def test_invalid_mass_shows_the_cli_error_and_the_page_keeps_working(page):
    before = page.inner_text('[data-out="settling_time"]')
    change(page, "tmd.mass", "-1")
    msg = page.inner_text('[data-error="tmd.mass"]')
    err = cli("simulate", "--set", "tmd.mass=-1")
    assert err.returncode == 2
    assert err.stderr.strip() == f"cdpr-tmd: error: {msg}"
    assert page.inner_text('[data-out="settling_time"]') == before  # the last good answer
    change(page, "tmd.mass", "0.05")
    assert page.inner_text('[data-error="tmd.mass"]') == ""
    assert page.inner_text('[data-out="settling_time"]') != before
    assert page.console_errors == []


def test_exported_toml_round_trips_through_simulate(page, tmp_path):
    change(page, "tmd.damping", "0.3")
    change(page, "pose.x", "0.1")
    with page.expect_download() as dl:
        page.click("#export")
    path = tmp_path / "case.toml"
    dl.value.save_as(path)
    ref = json.loads(cli("simulate", str(path), "--json").stdout)
    shown = float(page.inner_text('[data-out="settling_time"]'))
    assert abs(shown - ref["settling_time"]) <= 1e-9 * abs(ref["settling_time"])
    sets = cli("simulate", "--json", "--set", "tmd.damping=0.3", "--set", "pose.x=0.1")
    assert json.loads(sets.stdout)["settling_time"] == ref["settling_time"]
    cmd = page.inner_text('[data-out="command"]')
    assert "--set tmd.damping=0.3" in cmd and "--set pose.x=0.1" in cmd
    assert page.console_errors == []


def test_optimise_from_here_sets_the_controls(page):
    before = float(page.inner_text('[data-out="settling_time"]'))
    k0 = page.input_value('[name="tmd.stiffness"]')
    n = int(page.get_attribute("body", "data-updates"))
    page.click("#optimize")
    page.wait_for_selector('body[data-map-optimize="done"]', timeout=600_000)
    wait_for_update(page, n)
    assert page.input_value('[name="tmd.stiffness"]') != k0
    assert float(page.inner_text('[data-out="settling_time"]')) <= before
    assert "optimum at this mass" in page.inner_text('[data-map-note="optimize"]')
    assert page.console_errors == []


def test_a_load_kind_shows_its_controls_and_simulates_metrics(page):
    assert not page.is_visible('[name="excitation.amplitude"]')  # the impulse: hidden
    n = int(page.get_attribute("body", "data-updates"))
    page.select_option('[name="excitation.kind"]', "harmonic")
    wait_for_update(page, n)
    assert page.is_visible('[name="excitation.amplitude"]')
    assert not page.is_visible('[name="excitation.impulse"]')
    change(page, "excitation.duration", "5")
    cmd = page.inner_text('[data-out="command"]').split()
    sets = [w for w in cmd[2:] if w != "--set"]
    assert "excitation.kind=harmonic" in sets
    ref = json.loads(cli("simulate", "--json", *(a for s in sets for a in ("--set", s))).stdout)
    shown = float(page.inner_text('[data-out="rms_z1"]'))
    assert abs(shown - ref["rms_z1"]) <= 1e-9 * ref["rms_z1"]
    assert float(page.inner_text('[data-out="steady_amplitude"]')) == pytest.approx(
        ref["steady_amplitude"], rel=1e-9
    )
    assert page.console_errors == []
