"""The explorer's computations, with no web server in them (``docs/explorer.md``).

An :class:`Explorer` holds the base configuration (the ``explore`` command's CONFIG
and ``--set`` items) and answers, for the values of the page's controls (configuration
key -> the text typed, as ``--set KEY=VALUE`` would take it):

- :meth:`Explorer.evaluate`: every control checked as the CLI checks it (``load_config``
  with the controls as overrides; a bad value is the CLI's ``ConfigError`` message,
  attributed to its control), then the response (the engine's ``simulate``, the same
  call as ``cdpr-tmd simulate``), its band, settling time, peak and TMD stroke, the
  linear eigenvalues and the Den Hartog and H2 tunings at this mass
  (:func:`~cdpr_tmd.catalog.linear.linear_summary`);
- :meth:`Explorer.toml` (the text ``simulate`` reads) and :meth:`Explorer.command` (the
  equivalent ``cdpr-tmd simulate --set ...``);
- :meth:`Explorer.start_map`: the (m_a, k_a) settling map at the pose or the workspace
  map of the design, computed in a background thread in small chunks, with its
  progress, cached per configuration.

Every kernel call goes through one lock (:data:`KERNEL_LOCK`), so a live update waits
at most one map chunk (each call already uses all of numba's threads: the kernels run
on Python threads of their own, :func:`cdpr_tmd.numerics.engine._on_threads`, not on
numba's threading layer).
"""

from __future__ import annotations

import math
import shlex
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cdpr_tmd.catalog.linear import linear_summary
from cdpr_tmd.config import case_from_config, config_to_toml, load_config
from cdpr_tmd.config.grids import sweep_axes, workspace_axes
from cdpr_tmd.config.loader import parse_override
from cdpr_tmd.errors import CdprTmdError, ConfigError
from cdpr_tmd.model.case import Case
from cdpr_tmd.model.validity import tmd_strokes, validity_warnings
from cdpr_tmd.numerics.engine import simulate, simulate_batch

#: The page's controls: configuration key -> (label, unit, kind: "number" or "choice").
CONTROLS: dict[str, tuple[str, str, str]] = {
    "tmd.mass": ("TMD mass m_a", "kg", "number"),
    "tmd.stiffness": ("TMD stiffness k_a", "N/m", "number"),
    "tmd.damping": ("TMD damping b_a", "N s/m", "number"),
    "pose.x": ("pose x", "m", "number"),
    "pose.y": ("pose y", "m", "number"),
    "excitation.impulse": ("impulse J", "N s", "number"),
    "robot.pretension": ("pretension pt", "N", "number"),
    "settling.band": ("settling band", "", "number"),
    "tmd.kind": ("TMD kind", "", "choice"),
    "excitation.kind": ("excitation kind", "", "choice"),
    # the loads' own keys (docs/loads.md), shown for the kinds that use them (VISIBLE_WHEN)
    "excitation.peak_force": ("peak force", "N", "number"),
    "excitation.amplitude": ("force amplitude", "N", "number"),
    "excitation.frequency": ("force frequency", "Hz", "number"),
    "excitation.frequency_start": ("sweep from", "Hz", "number"),
    "excitation.frequency_end": ("sweep to", "Hz", "number"),
    "excitation.rms": ("force rms", "N", "number"),
    "excitation.frequency_low": ("band from", "Hz", "number"),
    "excitation.frequency_high": ("band to", "Hz", "number"),
    "excitation.duration": ("load duration", "s", "number"),
    "excitation.seed": ("random seed", "", "number"),
    "base.kind": ("frame motion", "", "choice"),
    "base.amplitude": ("frame amplitude", "m", "number"),
    "base.frequency": ("frame frequency", "Hz", "number"),
    "base.rms": ("frame rms", "m", "number"),
    "base.frequency_low": ("frame band from", "Hz", "number"),
    "base.frequency_high": ("frame band to", "Hz", "number"),
    "base.duration": ("frame duration", "s", "number"),
    "base.seed": ("frame seed", "", "number"),
}

#: The controls that only some kinds use: control -> (the choice control, its values
#: that use it).  The page shows them only then and sends only what it shows, so a
#: hidden control neither changes the case nor reports an error.
VISIBLE_WHEN: dict[str, tuple[str, tuple[str, ...]]] = {
    "excitation.impulse": ("excitation.kind", ("impulse",)),
    "excitation.peak_force": ("excitation.kind", ("half_sine", "rectangular")),
    "excitation.amplitude": ("excitation.kind", ("harmonic", "sweep")),
    "excitation.frequency": ("excitation.kind", ("harmonic",)),
    "excitation.frequency_start": ("excitation.kind", ("sweep",)),
    "excitation.frequency_end": ("excitation.kind", ("sweep",)),
    "excitation.rms": ("excitation.kind", ("random",)),
    "excitation.frequency_low": ("excitation.kind", ("random",)),
    "excitation.frequency_high": ("excitation.kind", ("random",)),
    "excitation.duration": (
        "excitation.kind",
        ("half_sine", "rectangular", "harmonic", "sweep", "random"),
    ),  # fmt: skip
    "excitation.seed": ("excitation.kind", ("random",)),
    "base.amplitude": ("base.kind", ("harmonic",)),
    "base.frequency": ("base.kind", ("harmonic",)),
    "base.rms": ("base.kind", ("random",)),
    "base.frequency_low": ("base.kind", ("random",)),
    "base.frequency_high": ("base.kind", ("random",)),
    "base.duration": ("base.kind", ("harmonic", "random")),
    "base.seed": ("base.kind", ("random",)),
}

#: Starting values of the loads' controls where the base configuration has 0 (the
#: value of a load it does not apply); "natural_frequency": the platform's linear
#: natural frequency at the pose (Hz, 3 digits).  A hidden control is not sent, so
#: these change nothing until their kind is chosen.
STARTING: dict[str, float | str] = {
    "excitation.peak_force": 1.0,
    "excitation.amplitude": 0.2,
    "excitation.frequency": "natural_frequency",
    "excitation.frequency_start": 0.5,
    "excitation.frequency_end": 10.0,
    "excitation.rms": 0.2,
    "excitation.frequency_low": 0.5,
    "excitation.frequency_high": 10.0,
    "excitation.duration": 1.0,
    "base.amplitude": 0.001,
    "base.frequency": "natural_frequency",
    "base.rms": 0.001,
    "base.frequency_low": 0.5,
    "base.frequency_high": 10.0,
    "base.duration": 1.0,
}

#: The forced-response metrics the page shows for a load other than the impulse
#: (:func:`~cdpr_tmd.numerics.forced.response_metrics`, as ``simulate --json``).
LOAD_READOUTS = ("rms_z1", "rms_acceleration", "steady_amplitude", "residual_settling_time")

#: Samples of the response (as ``simulate --plot/--csv``'s default ``--samples``: the
#: stroke is the one ``simulate --csv`` gives) and the most sent to the page.
N_SAMPLES = 4001
N_SENT = 801

#: Points per axis of the background maps (over the ``[sweep]`` and ``[workspace]``
#: extents of the configuration) and simulations per chunk between progress reports.
MAP_POINTS = {"settling": (21, 21), "workspace": (15, 15)}
MAP_CHUNK = 8
#: Seconds a map waits after its change before it starts (s).
MAP_DELAY = 0.3

#: "Optimise from here": (k_a, b_a) at this mass and pose by ``optimize_tmd``, smaller
#: than the ``optimize`` command's defaults so that it answers in seconds; the current
#: design and the Den Hartog and H2 tunings are its seeds (never worse than the current
#: design, stroke permitting).
OPTIMIZE_SETTINGS = {"popsize": 8, "generations": 10, "polish_points": 5, "polish_rounds": 2,
                     "candidates": 4}  # fmt: skip

#: One kernel call at a time (see the module docstring).
KERNEL_LOCK = threading.Lock()


def _load_metrics(case: Case, result) -> dict | None:
    """The forced-response metrics of :data:`LOAD_READOUTS` (SI, None where undefined)
    and their notes, for a load other than the impulse or a moving frame; else None."""
    if case.excitation.kind == "impulse" and not case.base.active:
        return None
    from cdpr_tmd.numerics.forced import response_metrics

    m = response_metrics(case, result)
    out: dict[str, Any] = {k: _finite(m[k]) for k in LOAD_READOUTS}
    out["load_end"] = _finite(m["load_end"])
    out["notes"] = list(m["notes"])
    return out


def _finite(v: float) -> float | None:
    return float(v) if v is not None and math.isfinite(v) else None


@dataclass
class MapJob:
    """One background map: ``done`` of ``total`` simulations, then ``result``
    (JSON-ready) or ``error`` (one line)."""

    kind: str
    total: int
    done: int = 0
    result: dict | None = None
    error: str | None = None
    cancelled: bool = False
    finished: threading.Event = field(default_factory=threading.Event)

    def run(self, work, *args) -> None:
        """``work(*args)``, in the job's thread: an error is the job's ``error`` (one
        line), and the job is finished whatever happens."""
        try:
            work(*args)
        except CdprTmdError as exc:
            self.error = str(exc)
        except Exception as exc:  # noqa: BLE001 - a background thread reports, never dies silently
            self.error = f"{type(exc).__name__}: {exc}"
        finally:
            self.finished.set()

    def state(self) -> dict:
        return {
            "kind": self.kind,
            "done": self.done,
            "total": self.total,
            "finished": self.finished.is_set(),
            "result": self.result,
            "error": self.error,
        }


class Explorer:
    """The explorer's state: the base configuration, the map cache and the jobs.

    Parameters
    ----------
    config : str or Path, optional
        The TOML file (as the CLI's CONFIG; default: the built-in case).
    overrides : sequence of str
        ``--set KEY=VALUE`` items applied before the controls.

    Raises
    ------
    ConfigError
        The base configuration is invalid (as the CLI says it).
    """

    def __init__(self, config: str | Path | None = None, overrides: tuple[str, ...] = ()):
        self.config = None if config is None else str(config)
        self.overrides = tuple(overrides)
        self.base = load_config(self.config, self.overrides, warn=None)
        if isinstance(self.base.get("tmd"), list):
            raise ConfigError("tmd", "the explorer takes one TMD ([tmd]), not a [[tmd]] array")
        case_from_config(self.base)  # a base that is no case is refused at the start
        self._cache: OrderedDict[tuple, dict] = OrderedDict()
        self._jobs: dict[int, MapJob] = {}
        self._next_job = 1
        self._lock = threading.Lock()
        self._live = 0  # live updates waiting or running: the maps give way to them

    # -- the controls -------------------------------------------------------------
    def initial_values(self) -> dict[str, str]:
        """The controls' starting text (the base configuration's values)."""
        out = {}
        hz = None
        for key in CONTROLS:
            section, name = key.split(".")
            value = self.base[section][name]
            if key in STARTING and value == 0:  # a load the base does not apply: a start
                start = STARTING[key]
                if start == "natural_frequency":
                    if hz is None:
                        hz = case_from_config(self.base).natural_frequency() / (2 * math.pi)
                    start = float(f"{hz:.3g}")
                value = start
            out[key] = _as_text(value)
        return out

    def choices(self) -> dict[str, list[str]]:
        """The allowed values of each choice control."""
        from cdpr_tmd.config.keys import KEYS

        out = {k: list(KEYS[k].options()) for k, v in CONTROLS.items() if v[2] == "choice"}
        for key in ("excitation.kind", "base.kind"):  # a record's file is the CONFIG's only
            section = key.split(".")[0]
            if not self.base[section].get("file"):
                out[key] = [v for v in out[key] if v != "record"]
        return out

    def _items(self, values: dict[str, Any]) -> list[str]:
        unknown = sorted(set(values) - set(CONTROLS))
        if unknown:
            raise ConfigError(unknown[0], f"not a control of the explorer ({', '.join(CONTROLS)})")
        shown = self.shown(values)
        return [f"{k}={str(values[k]).strip()}" for k in CONTROLS if k in shown]

    def shown(self, values: dict[str, Any]) -> dict[str, Any]:
        """``values`` without the controls their kind does not use (:data:`VISIBLE_WHEN`,
        the kind as ``values`` or else the base configuration sets it): as the page,
        which neither shows nor sends them."""
        out = {}
        for k, v in values.items():
            when = VISIBLE_WHEN.get(k)
            if when is not None:
                section, name = when[0].split(".")
                kind = str(values.get(when[0], self.base[section][name])).strip()
                if kind not in when[1]:
                    continue
            out[k] = v
        return out

    def resolve(self, values: dict[str, Any]) -> tuple[dict | None, dict[str, str], str | None]:
        """The configuration for ``values``, validated as ``--set`` items are.

        Returns
        -------
        cfg : dict or None
            The resolved configuration (None if any value is bad).
        errors : dict
            Control key -> the CLI's error message for its value.
        general : str or None
            An error that is no single control's (e.g. a pose outside the frame, or a
            key the excitation kind needs), as the CLI prints it.
        """
        items = self._items(values)
        try:  # the common case, all valid: one load
            cfg = load_config(self.config, self.overrides + tuple(items), warn=None)
            case_from_config(cfg)
            return cfg, {}, None
        except CdprTmdError:
            pass
        errors: dict[str, str] = {}
        for item in items:  # each control alone: its own message beside it
            key = item.split("=", 1)[0]
            try:
                load_config(self.config, self.overrides + (item,), warn=None)
            except ConfigError as exc:
                errors[key] = str(exc)
        if errors:
            return None, errors, None
        try:
            cfg = load_config(self.config, self.overrides + tuple(items), warn=None)
            case_from_config(cfg)
        except ConfigError as exc:
            keys = [k for k in str(exc.key).split("/") if k in CONTROLS]  # "pose.x/pose.y"
            if keys:
                return None, dict.fromkeys(keys, str(exc)), None
            return None, {}, str(exc)
        except CdprTmdError as exc:
            return None, {}, str(exc)
        return cfg, {}, None

    # -- the live update ------------------------------------------------------------
    def evaluate(self, values: dict[str, Any]) -> dict:
        """Everything the page shows after a change (JSON-ready, SI units).

        Returns
        -------
        dict
            ``ok``; ``errors`` (control key -> message) and ``error`` (or None); with
            ``ok``: ``settling_time`` (s, None if not settled), ``settled``, ``status``,
            ``peak`` (m), ``band`` (m), ``stroke`` (m, the largest over the TMDs, None
            without one), ``t`` and ``z1``, ``z2`` (a thinned copy of the response,
            s and m), ``linear`` (``eigenvalues`` with and without the TMD as [re, im]
            pairs in 1/s, ``natural_frequency_hz``, ``mass_ratio``, ``tunings``
            {``den_hartog``, ``h2``}: ``stiffness`` N/m, ``damping`` N s/m; or
            ``unavailable``: why not), ``warnings``, ``command`` and ``overrides``.
        """
        with self._lock:
            self._live += 1  # the maps give way until it is done
        try:
            return self._evaluate(values)
        finally:
            with self._lock:
                self._live -= 1

    def _evaluate(self, values: dict[str, Any]) -> dict:
        cfg, errors, general = self.resolve(values)
        if cfg is None:
            return {"ok": False, "errors": errors, "error": general}
        case = case_from_config(cfg)
        with KERNEL_LOCK:
            result = simulate(case, trajectory=True, n_samples=N_SAMPLES)
            loads = _load_metrics(case, result)
        traj = result.trajectory
        stroke = tmd_strokes(case, traj.y) if case.tmds else None
        step = max(1, (len(traj.t) - 1) // (N_SENT - 1))
        sel = slice(None, None, step)
        out = {
            "ok": True,
            "errors": {},
            "error": None,
            "settling_time": _finite(result.settling_time) if result.settled else None,
            "settled": bool(result.settled),
            "status": result.message,
            "peak": _finite(result.peak),
            "band": _finite(result.band),
            "t_end": _finite(result.t_end),
            "stroke": _finite(max(stroke)) if stroke else None,
            "t": _clean(traj.t[sel]),
            "z1": _clean(traj.z1[sel]),
            "z2": _clean(traj.z2[sel]) if case.tmd.enabled else None,
            "linear": _linear(case),
            "loads": loads,
            "warnings": validity_warnings(case, result.peak, stroke),
            "command": self.command(values),
            "overrides": self.changed(values),
        }
        return out

    # -- export -----------------------------------------------------------------------
    def changed(self, values: dict[str, Any]) -> list[str]:
        """The ``--set`` items of the controls whose value differs from the base."""
        out = []
        for item in self._items(values):
            section, key, value = parse_override(item)
            if self.base[section][key] != value:
                out.append(f"{section}.{key}={_as_text(value)}")
        return out

    def command(self, values: dict[str, Any]) -> str:
        """The equivalent ``cdpr-tmd simulate`` command line (shell-quoted)."""
        words = ["cdpr-tmd", "simulate"]
        if self.config is not None:
            words.append(self.config)
        for item in list(self.overrides) + self.changed(values):
            words += ["--set", item]
        return shlex.join(words)

    def toml(self, values: dict[str, Any]) -> str:
        """The case as TOML text (``config_to_toml``), what ``simulate`` reads.

        Raises
        ------
        ConfigError
            A control's value is invalid (its message).
        """
        return config_to_toml(self.config_for(values))

    def config_for(self, values: dict[str, Any]) -> dict:
        """The resolved configuration of ``values``, or the first error as a
        ConfigError (its message as the CLI prints it)."""
        cfg, errors, general = self.resolve(values)
        if cfg is None:
            if errors:
                key, msg = next(iter(errors.items()))
                raise ConfigError(key, msg.split(": ", 1)[-1])
            raise ConfigError("explore", general or "invalid")
        return cfg

    # -- background maps ------------------------------------------------------------------
    def start_map(self, kind: str, values: dict[str, Any]) -> int:
        """Start (or find in the cache) the map ``kind`` ("settling": the (m_a, k_a)
        map at the pose; "workspace": the design's settling time over the poses) for
        ``values``; returns the job id.  A newer job of the same kind cancels the older.

        Raises
        ------
        ConfigError
            ``kind`` unknown, or a control's value is invalid.
        """
        if kind not in MAP_POINTS:
            raise ConfigError("kind", f"must be one of {', '.join(MAP_POINTS)}, got {kind!r}")
        cfg = self.config_for(values)
        case = case_from_config(cfg)
        axes = _map_axes(kind, cfg, (case.tmd.mass, case.tmd.stiffness))
        cache_key = (kind, config_to_toml(cfg))
        job_id, job = self._new_job(kind, axes[0].size * axes[1].size)
        with self._lock:
            cached = self._cache.get(cache_key)
        if cached is not None:
            job.done, job.result = job.total, dict(cached, cached=True)
            job.finished.set()
            return job_id
        t = threading.Thread(
            target=job.run, args=(self._run_map, job, cache_key, kind, case, axes), daemon=True
        )
        t.start()
        return job_id

    def _new_job(self, kind: str, total: int) -> tuple[int, MapJob]:
        with self._lock:
            for job in self._jobs.values():
                if job.kind == kind and not job.finished.is_set():
                    job.cancelled = True
            job_id = self._next_job
            self._next_job += 1
            job = MapJob(kind, total)
            self._jobs[job_id] = job
            while len(self._jobs) > 64:  # forget the oldest jobs
                del self._jobs[next(iter(self._jobs))]
        return job_id, job

    def start_optimize(self, values: dict[str, Any]) -> int:
        """Start "optimise from here": the TMD stiffness and damping minimising the
        settling time at this pose and mass (:func:`~cdpr_tmd.studies.optimize.optimize_tmd`
        with :data:`OPTIMIZE_SETTINGS`, the ``[optimize]`` box, metric and stroke limit);
        returns the job id.  Its result: ``tmd`` {mass, stiffness, damping}, ``objective``
        (s), ``stroke`` (m), ``stroke_ok``, ``start`` (the current design's objective, s).
        Live updates wait while it runs (it holds the kernel lock).

        Raises
        ------
        ConfigError
            A control's value or an ``[optimize]`` key is invalid.
        """
        import dataclasses

        from cdpr_tmd.catalog.optimize import problem_from_config

        cfg = self.config_for(values)
        cfg = dict(cfg, optimize=dict(cfg["optimize"], tmd_count=1))
        problem = problem_from_config(cfg, objective="pose")
        t = problem.case.tmd
        lo, hi = problem.lo.copy(), problem.hi.copy()
        lo[0] = hi[0] = t.mass
        problem = dataclasses.replace(problem, lo=lo, hi=hi)
        seeds = [[t.mass, t.stiffness, max(t.damping, 1e-9)]]
        lin = _linear(problem.case)
        for tu in lin.get("tunings", {}).values():
            seeds.append([t.mass, tu["stiffness"], tu["damping"]])
        o = OPTIMIZE_SETTINGS
        total = len(seeds) + o["popsize"] * 2 * (o["generations"] + 1)
        total += o["polish_rounds"] * o["polish_points"] ** 2 + o["candidates"]
        job_id, job = self._new_job("optimize", total)
        threading.Thread(
            target=job.run, args=(self._run_optimize, job, problem, np.array(seeds)), daemon=True
        ).start()
        return job_id

    def _run_optimize(self, job: MapJob, problem, seeds: np.ndarray) -> None:
        from cdpr_tmd.studies.optimize import optimize_tmd

        def progress(n: int) -> None:
            job.done = min(job.total, job.done + n)

        with KERNEL_LOCK:
            res = optimize_tmd(problem, progress=progress, seeds=seeds, **OPTIMIZE_SETTINGS)
            start = simulate(problem.case)
        m, k, b = (float(v) for v in res.tmd[:3])
        job.result = {
            "kind": "optimize",
            "tmd": {"mass": m, "stiffness": k, "damping": b},
            "objective": _finite(res.objective),
            "stroke": _finite(res.stroke),
            "stroke_ok": bool(res.stroke_ok),
            "start": _finite(start.settling_time) if start.settled else None,
        }
        job.done = job.total

    def job(self, job_id: int) -> MapJob:
        """The job ``job_id`` (ConfigError if there is none)."""
        with self._lock:
            job = self._jobs.get(job_id)
        if job is None:
            raise ConfigError("job", f"no map job {job_id}")
        return job

    def _run_map(self, job: MapJob, cache_key, kind, case, axes) -> None:
        # Wait for the controls to rest (a newer change cancels this job), and build
        # the cases here, not in the request: the live updates keep the CPU.
        deadline = time.monotonic() + MAP_DELAY
        while time.monotonic() < deadline or self._live:
            if job.cancelled:
                job.error = "cancelled by a newer map"
                return
            time.sleep(0.01)
        cases = _map_cases(kind, case, *axes)
        times = np.empty(len(cases))
        for lo in range(0, len(cases), MAP_CHUNK):
            if job.cancelled:
                job.error = "cancelled by a newer map"
                return
            part = cases[lo : lo + MAP_CHUNK]
            while self._live:  # a live update first
                time.sleep(0.002)
            with KERNEL_LOCK:
                res = simulate_batch(part)
            ts = np.where(res.settled, res.settling_time, np.nan)
            times[lo : lo + len(part)] = ts
            job.done = lo + len(part)
        a, b = axes
        grid = times.reshape(len(a), len(b))
        result = {
            "kind": kind,
            "axes": [_clean(a), _clean(b)],
            "axis_names": (
                ["tmd.mass", "tmd.stiffness"] if kind == "settling" else ["pose.y", "pose.x"]
            ),
            "settling_time": [_clean(row) for row in grid],
            "marker": (
                [case.tmd.mass, case.tmd.stiffness] if kind == "settling" else [case.y, case.x]
            ),
            "cached": False,
        }
        with self._lock:
            self._cache[cache_key] = result
            while len(self._cache) > 16:
                self._cache.popitem(last=False)
        job.result = result


def _map_axes(
    kind: str, cfg: dict, design: tuple[float, float] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The map's two axes: (m_a kg, k_a N/m) over the ``[sweep]`` ranges, widened to
    take in ``design`` (m_a, k_a) when it lies outside them (so that its marker is on
    the map: the paper's k_a = 22.6 N/m is above the stated sweep's 20 N/m), or (y, x) m
    over the ``[workspace]`` extent; :data:`MAP_POINTS` each (1 for a point range)."""
    na, nb = MAP_POINTS[kind]
    lo, hi = sweep_axes(cfg) if kind == "settling" else workspace_axes(cfg)[::-1]
    spans = [[lo[0], lo[-1]], [hi[0], hi[-1]]]
    if kind == "settling" and design is not None:
        for span, v, size in zip(spans, design, (lo.size, hi.size), strict=True):
            if size > 1:
                span[0], span[1] = min(span[0], v), max(span[1], v)
    a = np.linspace(*spans[0], na) if lo.size > 1 else lo
    b = np.linspace(*spans[1], nb) if hi.size > 1 else hi
    return a, b


def _map_cases(kind: str, case: Case, a: np.ndarray, b: np.ndarray) -> list[Case]:
    """The map's cases, row-major (``a`` slowest)."""
    if kind == "settling":
        return [case.with_tmd(mass=m, stiffness=k) for m in a for k in b]
    return [case.at_pose(x, y) for y in a for x in b]


def _linear(case: Case) -> dict:
    """The linear readouts (eigenvalues, natural frequency, Den Hartog and H2)."""
    if not case.tmd.enabled or case.tmd.mass <= 0.0:
        return {"unavailable": "no TMD (tmd.enabled = false)"}
    try:
        s = linear_summary(case, numerical_optima=False)
    except CdprTmdError as exc:
        return {"unavailable": str(exc)}
    tun = s["tunings"]
    return {
        "eigenvalues": s["eigenvalues"],
        "natural_frequency_hz": s["natural_frequency"]["hz"],
        "mass_ratio": s["mass_ratio"],
        "tunings": {
            name: {"stiffness": tun[name]["stiffness"], "damping": tun[name]["damping"]}
            for name in ("den_hartog", "h2")
            if name in tun
        },
        "unavailable": s["tunings_unavailable"],
    }


def _clean(a) -> list:
    """A float array as a JSON list (NaN and infinities as None)."""
    return [float(v) if math.isfinite(v) else None for v in np.asarray(a, dtype=float)]


def _as_text(v: Any) -> str:
    """A configuration value as ``--set`` takes it."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, list):
        return "[" + ", ".join(_as_text(x) for x in v) + "]"
    return str(v)
