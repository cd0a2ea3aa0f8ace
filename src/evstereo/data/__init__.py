"""evstereo.data."""

from evstereo.data.synthetic import SyntheticStereo, collate  # noqa: F401

# isort: split
# Real data sets (DSEC, MVSEC) and the Stereo Blur converter.
from evstereo.data.dsec import DSEC  # noqa: F401
from evstereo.data.mvsec import MVSEC, mvsec_split  # noqa: F401
from evstereo.data.stereoblur import convert_stereoblur  # noqa: F401
