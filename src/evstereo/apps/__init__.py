"""evstereo.apps."""
