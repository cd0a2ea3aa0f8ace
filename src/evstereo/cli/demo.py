"""``evstereo demo``: placeholder replaced below."""
