"""evstereo.train."""
