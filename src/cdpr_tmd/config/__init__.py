"""Configuration: TOML files, ``--set`` overrides, validation, and the study grids.

One TOML file holds a case and the study grids; the built-in one is
``cdpr_tmd/data/paper.toml``.  Every key is declared once
(:data:`cdpr_tmd.config.keys.KEYS`); the schema, the checks, the table below, the one in
``docs/parameters.md`` and the comments of ``paper.toml`` come from that declaration.
A bad value raises :class:`~cdpr_tmd.errors.ConfigError` naming the key and the
allowed range.

Keys (SI units):

"""

from cdpr_tmd.config.keys import KEYS, key_table_text
from cdpr_tmd.config.loader import (
    SCHEMA,
    case_from_config,
    config_from_case,
    config_to_toml,
    default_config,
    load_case,
    load_config,
    merge,
    override_warnings,
    parse_override,
    read_config_file,
    tmd_tables,
    validate_tree,
)

__doc__ = (__doc__ or "") + key_table_text()

__all__ = [
    "KEYS",
    "SCHEMA",
    "case_from_config",
    "config_from_case",
    "config_to_toml",
    "default_config",
    "load_case",
    "load_config",
    "merge",
    "override_warnings",
    "parse_override",
    "read_config_file",
    "tmd_tables",
    "validate_tree",
]
