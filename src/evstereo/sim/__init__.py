"""evstereo.sim."""

from evstereo.sim.presets import PRESETS, SimulatorConfig  # noqa: F401
from evstereo.sim.simulator import EventSimulator, lin_log  # noqa: F401
