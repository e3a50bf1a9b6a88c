"""Kernel modules written by cdpr_tmd.numerics.codegen (one per model.kind); do not edit."""
