"""Configuration: TOML files, ``--set`` overrides, validation, and the study grids."""

from cdpr_tmd.config.loader import (
    SCHEMA,
    case_from_config,
    config_to_toml,
    default_config,
    load_case,
    load_config,
    merge,
    parse_override,
    validate_tree,
)

__all__ = [
    "SCHEMA",
    "case_from_config",
    "config_to_toml",
    "default_config",
    "load_case",
    "load_config",
    "merge",
    "parse_override",
    "validate_tree",
]
