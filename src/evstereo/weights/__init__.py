"""evstereo.weights."""
