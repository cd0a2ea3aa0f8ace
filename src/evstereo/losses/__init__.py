"""evstereo.losses."""
