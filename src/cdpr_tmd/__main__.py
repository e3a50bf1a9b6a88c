"""``python -m cdpr_tmd ...`` is the ``cdpr-tmd`` command."""

import sys

from cdpr_tmd.cli.main import main

sys.exit(main())
