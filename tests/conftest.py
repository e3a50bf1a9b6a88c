"""Shared test set-up: this folder on ``sys.path`` so that every test module can import
the shared reduced grids (``tests/small_grids.py``)."""

from __future__ import annotations

import sys
from pathlib import Path

_HERE = str(Path(__file__).resolve().parent)
if _HERE not in sys.path:
    sys.path.insert(0, _HERE)
