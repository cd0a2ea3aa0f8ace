"""evstereo.eval."""
