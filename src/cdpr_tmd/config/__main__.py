"""``python -m cdpr_tmd.config FILE.md ...``: regenerate the key tables of Markdown files
(``docs/parameters.md``) from the key declarations."""

from cdpr_tmd.config.keys import main

raise SystemExit(main())
