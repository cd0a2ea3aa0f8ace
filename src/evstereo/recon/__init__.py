"""evstereo.recon."""
