"""The explorer without a browser: validation as the CLI's, the export, the command,
the server's refusals (issue 20)."""

from __future__ import annotations

import json
import math
import socket
import threading
import urllib.error
import urllib.request

import pytest
import tomllib

from cdpr_tmd.cli.main import main
from cdpr_tmd.config import load_config
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.explore.server import STATIC, _static, is_loopback, make_server
from cdpr_tmd.explore.session import CONTROLS, Explorer


@pytest.fixture(scope="module")
def ex():
    return Explorer()


def test_bad_value_is_the_cli_message_beside_its_control(ex):
    cfg, errors, general = ex.resolve({"tmd.mass": "-1", "tmd.stiffness": "abc def"})
    assert cfg is None and general is None
    for key, text in (("tmd.mass", "-1"), ("tmd.stiffness", "abc def")):
        with pytest.raises(ConfigError) as exc:
            load_config(None, [f"{key}={text}"], warn=None)
        assert errors[key] == str(exc.value)


def test_pose_outside_the_frame_marks_both_pose_controls(ex):
    _, errors, _ = ex.resolve({"pose.x": "5"})
    assert set(errors) == {"pose.x", "pose.y"} and "leaves the frame" in errors["pose.x"]


def test_unknown_control_refused(ex):
    with pytest.raises(ConfigError, match="not a control"):
        ex.resolve({"solver.rtol": "1"})


def test_command_and_toml_carry_only_the_changes(ex):
    values = dict(ex.initial_values(), **{"tmd.damping": "0.3", "pose.y": "-0.1"})
    assert ex.command(values) == "cdpr-tmd simulate --set tmd.damping=0.3 --set pose.y=-0.1"
    cfg = tomllib.loads(ex.toml(values))
    assert cfg["tmd"]["damping"] == 0.3 and cfg["pose"]["y"] == -0.1
    assert cfg == load_config(None, ["tmd.damping=0.3", "pose.y=-0.1"], warn=None)
    with pytest.raises(ConfigError, match="tmd.mass"):
        ex.toml({"tmd.mass": "0"})


def test_initial_values_are_accepted_unchanged(ex):
    values = ex.initial_values()
    assert set(values) == set(CONTROLS)
    assert ex.changed(values) == []
    assert ex.resolve(values)[1:] == ({}, None)


def test_static_files_need_no_network():
    for name in STATIC:
        text = _static(name).decode()
        # The only URL is the SVG namespace (a name, never fetched).
        assert "http" not in text.replace("http://www.w3.org/2000/svg", ""), name


def test_loopback():
    assert is_loopback("127.0.0.1") and is_loopback("::1") and is_loopback("localhost")
    assert not is_loopback("0.0.0.0") and not is_loopback("192.168.1.2")


@pytest.mark.slow
def test_taken_port_is_exit_2_with_one_line(capsys):
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen()
    port = s.getsockname()[1]
    try:
        assert main(["explore", "--port", str(port)]) == 2
    finally:
        s.close()
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"cdpr-tmd: error: --port: port {port} on 127.0.0.1 is taken; choose another "
                   "with --port N"]  # fmt: skip


def test_bad_port_refused(ex):
    with pytest.raises(ConfigError, match=r"--port: must be an integer in \[0, 65535\]"):
        make_server(ex, "127.0.0.1", 70000)


def test_non_loopback_host_warns(ex, capsys):
    srv = make_server(ex, "0.0.0.0", 0)
    srv.server_close()
    assert "is not loopback" in capsys.readouterr().err


def test_server_serves_only_its_files_and_refuses_other_hosts(ex):
    srv = make_server(ex, "127.0.0.1", 0)
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    try:
        url = srv.url
        assert b'data-out="settling_time"' in urllib.request.urlopen(url).read()
        for path in ("../pyproject.toml", "static/app.js/..", "api/job/99", "%2e%2e/x"):
            with pytest.raises(urllib.error.HTTPError) as e:
                urllib.request.urlopen(url + path)
            assert e.value.code == 404, path
        req = urllib.request.Request(url, headers={"Host": "evil.example:80"})
        with pytest.raises(urllib.error.HTTPError) as e:
            urllib.request.urlopen(req)
        assert e.value.code == 403
        bad = urllib.request.Request(url + "api/export", data=b"[1]", method="POST")
        with pytest.raises(urllib.error.HTTPError) as e:
            urllib.request.urlopen(bad)
        assert e.value.code == 400 and "JSON object" in json.loads(e.value.read())["error"]
        body = json.dumps({"values": {"tmd.mass": "0.05"}}).encode()
        r = urllib.request.urlopen(urllib.request.Request(url + "api/export", data=body))
        assert r.headers["Content-Disposition"] == 'attachment; filename="case.toml"'
        assert tomllib.loads(r.read().decode())["tmd"]["mass"] == 0.05
    finally:
        srv.shutdown()
        srv.server_close()


@pytest.mark.slow
def test_linear_summary_without_optima_keeps_the_closed_forms():
    from cdpr_tmd.catalog.linear import linear_summary
    from cdpr_tmd.config import load_case

    case = load_case(None, ["tmd.mass=0.04"])
    full, quick = linear_summary(case), linear_summary(case, numerical_optima=False)
    assert quick["numerical_optima"] == {} and "max_decay_refined" not in quick["tunings"]
    assert full["numerical_optima"] and "max_decay_refined" in full["tunings"]
    for name in ("den_hartog", "h2", "max_decay"):
        assert quick["tunings"][name] == full["tunings"][name]
    assert quick["eigenvalues"] == full["eigenvalues"]


@pytest.mark.slow
def test_evaluate_is_simulate(ex):
    from cdpr_tmd.config import load_case
    from cdpr_tmd.numerics.engine import simulate

    out = ex.evaluate({"tmd.stiffness": "19"})
    ref = simulate(load_case(None, ["tmd.stiffness=19"]))
    assert out["ok"] and out["settling_time"] == ref.settling_time and out["peak"] == ref.peak
    lin = out["linear"]
    # Den Hartog's closed form: k_a = m_a (w_e / (1 + mu))^2, w_e the platform's alone.
    w = 2 * math.pi * lin["natural_frequency_hz"]
    mu = lin["mass_ratio"]
    k_dh = 0.057 * (w / (1 + mu)) ** 2
    assert lin["tunings"]["den_hartog"]["stiffness"] == pytest.approx(k_dh, rel=1e-12)
    assert out["command"] == "cdpr-tmd simulate --set tmd.stiffness=19"
    assert not ex.evaluate({"tmd.mass": "x y"})["ok"]


@pytest.mark.slow
def test_optimise_from_here_is_never_worse_and_is_what_simulate_gives(ex):
    from cdpr_tmd.config import load_case
    from cdpr_tmd.numerics.engine import simulate

    job = ex.job(ex.start_optimize({"tmd.stiffness": "20", "tmd.mass": "0.05"}))
    assert job.finished.wait(300) and job.error is None, job.error
    r = job.result
    assert r["tmd"]["mass"] == 0.05  # the mass stays
    assert r["stroke_ok"] and r["objective"] <= r["start"]
    best = load_case(None, ["tmd.mass=0.05", f"tmd.stiffness={r['tmd']['stiffness']!r}",
                            f"tmd.damping={r['tmd']['damping']!r}"])  # fmt: skip
    assert simulate(best).settling_time == pytest.approx(r["objective"], rel=1e-12)
    assert job.done == job.total


def test_settling_map_is_the_engine_over_the_sweep_ranges_and_is_cached(monkeypatch):
    import numpy as np

    from cdpr_tmd.config import load_case
    from cdpr_tmd.explore import session
    from cdpr_tmd.numerics.engine import simulate_batch

    monkeypatch.setattr(session, "MAP_POINTS", dict(session.MAP_POINTS, settling=(3, 4)))
    monkeypatch.setattr(session, "MAP_DELAY", 0.0)
    ex = Explorer()
    values = {"tmd.damping": "0.3"}
    job = ex.job(ex.start_map("settling", values))
    assert job.finished.wait(120) and job.error is None, job.error
    r = job.result
    from cdpr_tmd.config.grids import sweep_axes

    masses, stiff = sweep_axes(load_config(None, [], warn=None))  # the sweep's own ends
    assert r["axes"][0] == list(np.linspace(masses[0], masses[-1], 3))
    # widened to take in the design's k_a = 22.6 N/m (above the stated sweep's end), so
    # that its marker is on the map
    assert stiff[-1] < 22.6
    assert r["axes"][1] == list(np.linspace(stiff[0], 22.6, 4))
    m, k = r["marker"]
    assert r["axes"][0][0] <= m <= r["axes"][0][-1] and r["axes"][1][0] <= k <= r["axes"][1][-1]
    case = load_case(None, ["tmd.damping=0.3"])
    ref = simulate_batch([case.with_tmd(mass=m, stiffness=k) for m in r["axes"][0]
                          for k in r["axes"][1]])  # fmt: skip
    want = np.where(ref.settled, ref.settling_time, np.nan).reshape(3, 4)
    got = np.array(r["settling_time"], dtype=float)
    assert np.array_equal(got, want, equal_nan=True)
    assert r["marker"] == [0.057, 22.6] and job.done == job.total == 12
    again = ex.job(ex.start_map("settling", values))
    assert again.finished.is_set() and again.result["cached"]
    with pytest.raises(ConfigError, match="kind: must be one of settling, workspace"):
        ex.start_map("sweep", values)


def test_load_controls_apply_only_to_their_kind(ex):
    from cdpr_tmd.config import load_case
    from cdpr_tmd.numerics.engine import simulate
    from cdpr_tmd.numerics.forced import response_metrics

    values = ex.initial_values()
    # Hidden for the base's impulse: a bad amplitude changes nothing and is no error.
    assert ex.resolve(dict(values, **{"excitation.amplitude": "-1"}))[1:] == ({}, None)
    # Chosen, the load's controls (their starting values) make the case of simulate.
    harmonic = dict(values, **{"excitation.kind": "harmonic", "excitation.duration": "5"})
    sets = ex.changed(harmonic)
    assert "excitation.kind=harmonic" in sets
    assert any(s.startswith("excitation.amplitude=") for s in sets)
    assert any(s.startswith("excitation.frequency=") for s in sets)
    assert not any(s.startswith("excitation.impulse=") for s in sets)
    out = ex.evaluate(harmonic)
    case = load_case(None, sets)
    ref = response_metrics(case, simulate(case))
    assert out["ok"] and out["loads"]["rms_z1"] == ref["rms_z1"]
    assert out["loads"]["steady_amplitude"] == ref["steady_amplitude"]  # 10 periods in 5 s
    assert out["loads"]["residual_settling_time"] == ref["residual_settling_time"]
    bad = ex.evaluate(dict(harmonic, **{"excitation.amplitude": "-1"}))
    assert not bad["ok"] and "excitation.amplitude" in bad["errors"]
    assert ex.evaluate({})["loads"] is None  # the impulse: no load metrics


def test_record_kinds_need_a_configured_file(ex):
    ch = ex.choices()
    assert "record" not in ch["excitation.kind"] and "record" not in ch["base.kind"]
    assert "harmonic" in ch["base.kind"]
