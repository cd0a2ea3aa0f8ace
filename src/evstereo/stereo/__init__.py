"""evstereo.stereo."""
