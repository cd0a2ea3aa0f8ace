"""evstereo.data."""

from evstereo.data.synthetic import SyntheticStereo, collate  # noqa: F401
