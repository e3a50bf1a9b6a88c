"""A study backend that runs every batch on a given lane count (tests of the claim that
results do not depend on it, at the level of a whole study)."""

from __future__ import annotations

import inspect
from dataclasses import dataclass

from cdpr_tmd.numerics.engine import simulate_batch
from cdpr_tmd.studies.runner import Backend


@dataclass(frozen=True)
class Lanes(Backend):
    """A :class:`~cdpr_tmd.studies.runner.Backend` running every batch here on ``lanes``
    lanes, and every ``map`` of a function that takes ``lanes`` (the response metrics)."""

    lanes: int = 1

    def __call__(self, cases, progress=None):
        return simulate_batch(cases, lanes=self.lanes)

    def map(self, fn, cases):
        if "lanes" in inspect.signature(fn).parameters:
            return fn(list(cases), lanes=self.lanes)
        return super().map(fn, cases)
