"""evstereo.rig."""
