"""``python -m cdpr_tmd.numerics``: regenerate every built-in model's kernel module."""

from cdpr_tmd.numerics.codegen import main

raise SystemExit(main())
