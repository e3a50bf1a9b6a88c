"""Studies built on the engine: the TMD sweep (Fig. 8) and the workspace maps (Fig. 9)."""
