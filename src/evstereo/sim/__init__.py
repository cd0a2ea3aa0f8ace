"""evstereo.sim."""

from evstereo.sim.dataset import SimConfig, generate_dataset, simulate_sequence  # noqa: F401
from evstereo.sim.presets import PRESETS, SimulatorConfig  # noqa: F401
from evstereo.sim.render import Photometry, render_view  # noqa: F401
from evstereo.sim.rig import StereoRig  # noqa: F401
from evstereo.sim.scene import FAMILIES, Layer, Scene, generate_scene  # noqa: F401
from evstereo.sim.simulator import EventSimulator, lin_log  # noqa: F401
