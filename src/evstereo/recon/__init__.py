"""Event-to-image reconstruction: E2VID, FireNet and a non-learned high-pass filter, behind one
interface (:class:`Reconstructor`: ``reset``, ``step``, ``reconstruct``).

Examples:
    >>> from evstereo import recon
    >>> rec = recon.build("filter")
    >>> rec.name, recon.NAMES
    ('filter', ('e2vid', 'filter', 'firenet'))
"""

from evstereo.recon.base import (
    NetReconstructor,
    ReconNet,
    ReconOutput,
    Reconstructor,
    RecurrentState,
    check_voxel,
)
from evstereo.recon.e2vid import E2VID, E2VIDConfig
from evstereo.recon.filter import FilterConfig, FilterReconstructor
from evstereo.recon.firenet import FireNet, FireNetConfig
from evstereo.recon.registry import (
    CONFIGS,
    NAMES,
    build,
    build_net,
    config_from_dict,
    from_config,
    load_recon_config,
    make_config,
)
from evstereo.recon.weights import load_weights, save_weights, shipped_weights_path

__all__ = [
    "CONFIGS",
    "E2VID",
    "NAMES",
    "E2VIDConfig",
    "FilterConfig",
    "FilterReconstructor",
    "FireNet",
    "FireNetConfig",
    "NetReconstructor",
    "ReconNet",
    "ReconOutput",
    "Reconstructor",
    "RecurrentState",
    "build",
    "build_net",
    "check_voxel",
    "config_from_dict",
    "from_config",
    "load_recon_config",
    "load_weights",
    "make_config",
    "save_weights",
    "shipped_weights_path",
]
