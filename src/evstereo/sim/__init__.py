"""evstereo.sim."""
