"""evstereo.viz."""
