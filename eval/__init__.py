"""eval package of usv-mj (see docs/paper_map.md)."""
