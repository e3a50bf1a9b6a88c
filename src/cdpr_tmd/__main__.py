"""``python -m cdpr_tmd ...`` is the ``cdpr-tmd`` command."""

import sys

from .cli import main

sys.exit(main())
