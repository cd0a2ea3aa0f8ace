"""evstereo.data."""
