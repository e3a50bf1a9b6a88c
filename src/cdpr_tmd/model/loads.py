"""The loads of :class:`~cdpr_tmd.model.params.Excitation` beyond the paper's impulse
(``docs/loads.md``): the force records of the random and record kinds, the force as a
NumPy function of time (the reference the compiled engine is tested against, and the
``f_N`` column of ``simulate --csv``), and the checks that need the solver.

The compiled kernels evaluate the same force themselves
(:func:`cdpr_tmd.numerics.kernel_support.applied_force`); what they get from here is
each record as a table (times, forces) and the largest step the load allows
(:func:`max_step`).

A random record is a function of the configuration only (``rms``, ``frequency_low``,
``frequency_high``, ``duration``, ``seed``): it is generated where the cases are packed
and travels with them, so every lane count, thread and cluster worker integrates the
same numbers.
"""

from __future__ import annotations

import functools
import hashlib
import math
import os
from pathlib import Path

import numpy as np

from cdpr_tmd.errors import ConfigError
from cdpr_tmd.fileio import read_csv_rows
from cdpr_tmd.model.params import Base, Excitation, Solver, fmt_number

#: The solver takes at least this many steps per period of a harmonic or swept force
#: (its step is at most ``1 / (MIN_STEPS_PER_PERIOD f)``).
MIN_STEPS_PER_PERIOD = 8
#: A random record is sampled at this multiple of ``frequency_high`` (linear
#: interpolation then loses ``1 - sinc^2(1/16)`` = 1.3 % of the power at the band's top).
RANDOM_OVERSAMPLE = 16
#: Most samples a force record (random or from a file) may have.
MAX_RECORD_SAMPLES = 1 << 21
#: Largest record file read, bytes.
MAX_RECORD_BYTES = 64 << 20
#: The excitation kinds whose force is a table of (time, force) interpolated linearly.
TABLE_KINDS = ("random", "record")


def random_record(ex: Excitation) -> tuple[np.ndarray, np.ndarray]:
    """The band-limited Gaussian force record of a ``random`` excitation.

    On the grid ``t_k = k dt``, ``k = 0..n-1``, ``dt = duration / (n - 1)``, ``n =
    ceil(duration * RANDOM_OVERSAMPLE * frequency_high) + 1``: the real FFT of the
    record has independent standard normal real and imaginary parts (numpy's
    ``default_rng(seed)``, drawn for every bin, so changing the band does not reshuffle
    the others) at the bins with ``frequency_low <= f <= frequency_high`` and zero
    elsewhere; its inverse FFT is scaled to the root mean square ``rms`` exactly.

    Returns
    -------
    t : ndarray, shape (n,)
        s, from 0 to ``duration``.
    f : ndarray, shape (n,)
        N.
    """
    return _random_record(
        ex.rms, ex.frequency_low, ex.frequency_high, ex.duration, ex.seed, ex.section
    )


@functools.lru_cache(maxsize=16)
def _random_record(rms: float, f_lo: float, f_hi: float, duration: float, seed: int,
                   section: str = "excitation"):  # fmt: skip
    n = random_samples(duration, f_hi)
    dt = duration / (n - 1)
    freqs = np.fft.rfftfreq(n, dt)
    rng = np.random.default_rng(seed)
    spec = rng.standard_normal(freqs.size) + 1j * rng.standard_normal(freqs.size)
    spec[(freqs < f_lo) | (freqs > f_hi)] = 0.0
    x = np.fft.irfft(spec, n)
    power = float(np.mean(x * x))
    if not power > 0.0:
        raise ConfigError(
            f"{section}.frequency_low",
            f"the band [{f_lo:g}, {f_hi:g}] Hz holds no frequency of the record's FFT (its "
            f"resolution is 1 / duration = {1.0 / (n * dt):.4g} Hz): widen the band or "
            f"lengthen {section}.duration",
        )
    x *= rms / math.sqrt(power)
    t = np.arange(n) * dt
    t[-1] = duration
    t.flags.writeable = False
    x.flags.writeable = False
    return t, x


def random_samples(duration: float, f_hi: float) -> int:
    """Samples of a random record of ``duration`` s up to ``f_hi`` Hz."""
    return int(math.ceil(duration * RANDOM_OVERSAMPLE * f_hi)) + 1


def read_record(
    path: str | Path, key: str = "excitation.file", quantity: str = "force (N)"
) -> tuple[np.ndarray, np.ndarray]:
    """Read a force record: a CSV of ``time (s), force (N)`` rows (or, for the frame's
    motion, ``key = "base.file"``, of ``time (s), z_b (m)`` rows: ``quantity``).

    Blank lines and lines starting with ``#`` are skipped; the first other line may
    be a header (two fields, neither a number).  At least two rows; times finite,
    ``>= 0`` and strictly increasing; values finite.

    Raises
    ------
    ConfigError
        Naming ``key``, the file and the line.
    """

    def _line_error(path: str, line: int, what: str) -> ConfigError:
        return ConfigError(key, f"{path}, line {line}: {what}")

    name = str(path)
    times: list[float] = []
    forces: list[float] = []
    header_ok = True
    for number, fields in read_csv_rows(path, MAX_RECORD_BYTES,
                                        lambda problem: ConfigError(key, name + problem)):  # fmt: skip
        line = ",".join(fields)
        if len(fields) != 2:
            raise _line_error(
                name, number, f"needs two fields, time (s), {quantity}; got {line!r}"
            )
        try:
            t, f = float(fields[0]), float(fields[1])
        except ValueError:
            if header_ok and not any(_is_float(c) for c in fields):
                header_ok = False
                continue
            raise _line_error(name, number, f"not a number: {line!r}") from None
        header_ok = False
        if not (math.isfinite(t) and math.isfinite(f)):
            raise _line_error(name, number, f"time and value must be finite, got {line!r}")
        if t < 0.0:
            raise _line_error(name, number, f"time must be >= 0 s, got {t!r}")
        if times and not t > times[-1]:
            raise _line_error(
                name, number, f"times must increase strictly, got {t!r} s after {times[-1]!r} s"
            )
        if len(times) >= MAX_RECORD_SAMPLES:
            raise _line_error(name, number, f"more than {MAX_RECORD_SAMPLES} rows")
        times.append(t)
        forces.append(f)
    if len(times) < 2:
        raise ConfigError(
            key, f"{name}: needs at least two rows of time (s), {quantity}, got {len(times)}"
        )
    t_arr, f_arr = np.array(times), np.array(forces)
    t_arr.flags.writeable = False
    f_arr.flags.writeable = False
    return t_arr, f_arr


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


_RECORDS: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}


def cached_read(path: str, read, cache: dict, most: int = 16, tag: str = ""):
    """``read(path)``, once per file version (``tag``, path, size, modification time),
    kept in ``cache`` (at most about ``most`` versions)."""
    try:
        st = os.stat(path)
        key = (tag, os.path.abspath(path), st.st_size, st.st_mtime_ns)
    except OSError:
        key = None
    hit = cache.get(key) if key is not None else None
    if hit is None:
        hit = read(path)
        if key is not None:
            if len(cache) > most:
                cache.clear()
            cache[key] = hit
    return hit


def _file_record(path: str, section: str = "excitation") -> tuple[np.ndarray, np.ndarray]:
    """:func:`read_record`, once per file version (path, size, modification time); a
    bad file's error names ``<section>.file``."""
    quantity = "z_b (m)" if section == "base" else "force (N)"
    return cached_read(path, lambda p: read_record(p, f"{section}.file", quantity), _RECORDS,
                       tag=section)  # fmt: skip


def load_record(ex: Excitation | Base) -> tuple[np.ndarray, np.ndarray]:
    """The (times s, forces N) table of a ``random`` or ``record`` excitation (of a
    :class:`~cdpr_tmd.model.params.Base`: times s, z_b m)."""
    if ex.kind == "random":
        return random_record(ex)
    if ex.kind == "record":
        return _file_record(ex.file, ex.section)
    raise ValueError(f"excitation kind {ex.kind!r} has no force record")


def record_digest(ex: Excitation | Base) -> str:
    """The SHA-256 of a ``record`` excitation's table (times s, forces N, as read), ""
    for every other kind (their force is a function of their keys alone).  A study key
    includes it (:func:`cdpr_tmd.studies.runner.case_key`), so that an edited record
    file is never taken for the one a results file or checkpoint was made from."""
    if ex.kind != "record":
        return ""
    t, f = load_record(ex)
    h = hashlib.sha256()
    for a in (t, f):
        h.update(np.ascontiguousarray(a, dtype=float).tobytes())
    return h.hexdigest()


def load_end(ex: Excitation) -> float:
    """Time (s) after which no force acts: ``Excitation.force_end``, a record's last time."""
    if ex.kind == "record":
        return float(load_record(ex)[0][-1])
    return ex.force_end


def highest_frequency(ex: Excitation) -> float:
    """The highest frequency (Hz) of the load that the step must resolve (a record's:
    the Nyquist frequency of its smallest interval); 0 for the impulse, pulses, none."""
    if ex.kind == "harmonic":
        return ex.frequency
    if ex.kind == "sweep":
        return max(ex.frequency_start, ex.frequency_end)
    if ex.kind in TABLE_KINDS:
        t = load_record(ex)[0]
        return 0.5 / float(np.min(np.diff(t)))
    return 0.0


def max_step(ex: Excitation) -> float:
    """The largest solver step (s) the load allows: ``1 / (MIN_STEPS_PER_PERIOD f)``
    for a harmonic or swept force of highest frequency f, a record's smallest interval
    (so no step jumps over a sample), inf otherwise."""
    if ex.kind in ("harmonic", "sweep"):
        return 1.0 / (MIN_STEPS_PER_PERIOD * highest_frequency(ex))
    if ex.kind in TABLE_KINDS:
        return float(np.min(np.diff(load_record(ex)[0])))
    return math.inf


def force_scale(ex: Excitation) -> float:
    """An impulse scale of the load, N s: its force over its highest angular frequency
    (``F / (2 pi f)``; a random force's rms, a record's largest |force|).  Over the
    platform mass it is the velocity scale that ``solver.atol`` is relative to
    (:func:`cdpr_tmd.numerics.packing.reference_velocity`); 0 for the other kinds."""
    if ex.kind in ("harmonic", "sweep"):
        amp = ex.amplitude
    elif ex.kind == "random":
        amp = ex.rms
    elif ex.kind == "record":
        amp = float(np.max(np.abs(load_record(ex)[1])))
    else:
        return 0.0
    return amp / (2.0 * math.pi * highest_frequency(ex))


def velocity_scale(base: Base) -> float:
    """The frame motion's velocity scale (m/s): ``2 pi f Z`` for a harmonic of
    amplitude Z, a table's largest |dz_b/dt| (its steepest interval); 0 for ``none``.
    ``solver.atol`` is relative to it (:func:`cdpr_tmd.numerics.packing.reference_velocity`)."""
    if base.kind == "harmonic":
        return 2.0 * math.pi * base.frequency * base.amplitude
    if base.kind in TABLE_KINDS:
        t, z = load_record(base)
        return float(np.max(np.abs(np.diff(z) / np.diff(t))))
    return 0.0


def sweep_phase(ex: Excitation, t: np.ndarray) -> np.ndarray:
    """The sweep's phase angle (rad) at ``t`` (s), without ``ex.phase``: linear chirp
    ``2 pi (f0 t + (f1 - f0) t^2 / (2 T))``, logarithmic ``2 pi f0 (exp(b t) - 1) / b``
    with ``b = ln(f1 / f0) / T`` (the linear one when ``f1 = f0``)."""
    f0, f1, dur = ex.frequency_start, ex.frequency_end, ex.duration
    t = np.asarray(t, dtype=float)
    if ex.chirp == "logarithmic" and f1 != f0:
        b = math.log(f1 / f0) / dur
        return 2.0 * math.pi * f0 / b * np.expm1(b * t)
    return 2.0 * math.pi * (f0 * t + 0.5 * (f1 - f0) / dur * t * t)


def velocity(base: Base, t: np.ndarray | float) -> np.ndarray:
    """dz_b/dt (m/s) of the frame's motion at times ``t`` (s), in NumPy (what the
    compiled engine uses: analytic for the harmonic, the interval's slope for a table;
    0 outside ``[0, end]``)."""
    t = np.asarray(t, dtype=float)
    on = (t >= 0.0) & (t <= load_end(base))
    if base.kind == "harmonic":
        w = 2.0 * np.pi * base.frequency
        v = base.amplitude * w * np.cos(w * t)
    elif base.kind in TABLE_KINDS:
        tt, zz = load_record(base)
        c = np.clip(np.searchsorted(tt, t, side="right") - 1, 0, tt.size - 2)
        v = (zz[c + 1] - zz[c]) / (tt[c + 1] - tt[c])
        v = np.where(t < tt[0], 0.0, v)
    else:
        v = np.zeros_like(t)
    return np.where(on, v, 0.0)


def force(ex: Excitation | Base, t: np.ndarray | float) -> np.ndarray:
    """The applied force f(t) (N) at times ``t`` (s), in NumPy: 0 outside
    ``[0, load end]`` (an impulse is an initial velocity, not a force).  Of a
    :class:`~cdpr_tmd.model.params.Base`: the frame's displacement z_b(t) (m)."""
    t = np.asarray(t, dtype=float)
    kind = ex.kind
    on = (t >= 0.0) & (t <= load_end(ex))
    if kind == "half_sine":
        f = ex.peak_force * np.sin(np.pi * t / ex.duration)
    elif kind == "rectangular":
        f = np.full_like(t, ex.peak_force)
    elif kind == "harmonic":
        f = ex.amplitude * np.sin(2.0 * np.pi * ex.frequency * t + ex.phase)
    elif kind == "sweep":
        f = ex.amplitude * np.sin(sweep_phase(ex, t) + ex.phase)
    elif kind in TABLE_KINDS:
        tt, ff = load_record(ex)
        f = np.interp(t, tt, ff, left=0.0, right=0.0)
    else:
        f = np.zeros_like(t)
    return np.where(on, f, 0.0)


def check_load(ex: Excitation | Base, solver: Solver) -> None:
    """Check what of a load (or of the frame's motion, a :class:`~cdpr_tmd.model.params.Base`,
    whose keys are then named ``base.*``) depends on the solver, and read its record.

    Raises
    ------
    ConfigError
        A record file that cannot be read (naming ``excitation.file`` and the line); a
        load lasting past ``solver.t_max`` (naming ``excitation.duration``, or the
        file); a random record of more than :data:`MAX_RECORD_SAMPLES` samples (naming
        ``excitation.frequency_high``); a frequency so high that the step budget
        ``solver.max_steps`` cannot give :data:`MIN_STEPS_PER_PERIOD` steps per period
        (or one per record interval) over the load (naming the frequency key).
    """
    kind = ex.kind
    sec = ex.section
    if kind not in ("harmonic", "sweep", *TABLE_KINDS):
        return
    if kind == "random":
        n = random_samples(ex.duration, ex.frequency_high)
        if n > MAX_RECORD_SAMPLES:
            lim = (MAX_RECORD_SAMPLES - 1) / (RANDOM_OVERSAMPLE * ex.duration)
            raise ConfigError(
                f"{sec}.frequency_high",
                f"the record of {fmt_number(ex.duration)} s sampled at {RANDOM_OVERSAMPLE} x "
                f"frequency_high would have {n} samples, more than {MAX_RECORD_SAMPLES}: "
                f"frequency_high must be at most {lim:.6g} Hz for this duration",
            )
    end = load_end(ex)
    duration_key = f"{sec}.file" if kind == "record" else f"{sec}.duration"
    if math.isfinite(end) and end > solver.t_max:
        raise ConfigError(
            duration_key,
            f"the load lasts until {end:g} s, past solver.t_max = {solver.t_max:g} s",
        )
    span = min(end, solver.t_max)
    h = max_step(ex)
    steps = span / h
    if steps > solver.max_steps:
        key = {"harmonic": f"{sec}.frequency", "random": f"{sec}.frequency_high",
               "record": f"{sec}.file"}.get(kind)  # fmt: skip
        if key is None:
            key = (
                "excitation.frequency_end"
                if ex.frequency_end >= ex.frequency_start
                else "excitation.frequency_start"
            )
        budget = f"solver.max_steps = {solver.max_steps} allows no more over {span:g} s"
        if kind == "record":
            raise ConfigError(
                key,
                f"its smallest interval, {h:g} s, is the solver's largest step (no step jumps "
                f"over a sample): at least {steps:.4g} steps, and {budget}",
            )
        per = RANDOM_OVERSAMPLE if kind == "random" else MIN_STEPS_PER_PERIOD
        if kind == "random":
            why = f"one step per record sample, {per} samples per period of frequency_high"
        else:
            why = f"at least {per} steps per period of the load's highest frequency"
        raise ConfigError(
            key,
            f"must be at most {solver.max_steps / (span * per):.6g} Hz for this load: the "
            f"solver takes {why} (docs/loads.md), and {budget}",
        )
