"""Result status codes, a named enum used by the Python side and inside the kernels
(``Status.SETTLED.value`` compiles to a constant)."""

from __future__ import annotations

from enum import IntEnum


class Status(IntEnum):
    """Outcome of one simulation (column ``O_STATUS`` of a result row)."""

    RUNNING = -1  #: inside the kernel only: not finished yet
    SETTLED = 0  #: inside the band for good (certified, ``docs/settling.md``)
    NOT_SETTLED = 1  #: t_max reached outside the band (or, passive model, before the certificate)
    FAILED_NONFINITE = 2  #: the state became NaN or infinite
    FAILED_STEP_SIZE = 3  #: the step size underflowed (or became NaN)
    FAILED_MAX_STEPS = 4  #: solver.max_steps trial steps were taken

    @property
    def message(self) -> str:
        return STATUS_NAMES[self]


STATUS_NAMES = {
    Status.RUNNING: "running",
    Status.SETTLED: "settled",
    Status.NOT_SETTLED: "not settled by t_max",
    Status.FAILED_NONFINITE: "failed: non-finite state",
    Status.FAILED_STEP_SIZE: "failed: step size underflow",
    Status.FAILED_MAX_STEPS: "failed: solver.max_steps reached",
}

# Layout of one row of the output array.
O_STATUS = 0  #: Status
O_SETTLING = 1  #: settling time, s (NaN unless settled)
O_PEAK = 2  #: largest |watched state|, m
O_BAND = 3  #: band half-width, m
O_T_END = 4  #: time the integration stopped, s
O_STEPS = 5  #: accepted steps
O_REJECTED = 6  #: rejected steps
O_FEV = 7  #: right-hand-side evaluations
O_E0 = 8  #: energy after the impulse (for pulses: when the pulse ends), J
O_E_END = 9  #: energy at t_end, J
O_T_PEAK = 10  #: time of the peak, s
O_LAST_REENTRY = 11  #: last re-entry into the band, s (NaN if outside at the end)
#: certified settling time, s: when the energy fell below the band energy (from then on
#: the watched state cannot leave the band; an upper bound of the settling time that is
#: continuous in the parameters); NaN unless settled by that test (passive models)
O_T_CERTIFIED = 12
N_OUT = 13

# Excitation kinds (the applied force f(t); an impulse is an initial velocity).
FORCE_NONE = 0
FORCE_HALF_SINE = 1
FORCE_RECTANGULAR = 2
FORCE_HARMONIC = 3  #: amp sin(P0 t + P1)
FORCE_SWEEP_LINEAR = 4  #: amp sin(t (P0 + P2 t) + P1)
FORCE_SWEEP_LOG = 5  #: amp sin(P0 expm1(P2 t) + P1)
FORCE_TABLE = 6  #: linear interpolation in a (time, force) table
#: Force parameters per simulation (the ``P*`` above; ``PackedBatch.force_par``).
N_FORCE_PAR = 3

BAND_RELATIVE = 0
BAND_ABSOLUTE = 1
