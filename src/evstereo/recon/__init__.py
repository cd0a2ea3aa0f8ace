"""Event-to-image reconstruction: E2VID, FireNet and a non-learned high-pass filter, behind one
interface (:class:`Reconstructor`: ``reset``, ``step``, ``reconstruct``).

Examples:
    >>> from evstereo import recon
    >>> rec = recon.build("filter")
    >>> rec.name, recon.known_reconstructors()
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
    RECONSTRUCTORS,
    build,
    build_net,
    config_from_dict,
    from_config,
    known_reconstructors,
    learned_reconstructors,
    load_recon_config,
    make_config,
    register_reconstructor,
)
from evstereo.recon.weights import load_weights, save_weights, shipped_weights_path

register_reconstructor("e2vid", E2VIDConfig, net=E2VID)
register_reconstructor("filter", FilterConfig, reconstructor=FilterReconstructor)
register_reconstructor("firenet", FireNetConfig, net=FireNet)


def __getattr__(name: str):  # noqa: ANN202 - NAMES and CONFIGS as of now
    if name in ("NAMES", "CONFIGS"):
        from evstereo.recon import registry

        return getattr(registry, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "E2VID",
    "RECONSTRUCTORS",
    "E2VIDConfig",
    "FilterConfig",
    "FilterReconstructor",
    "FireNet",
    "FireNetConfig",
    "known_reconstructors",
    "learned_reconstructors",
    "register_reconstructor",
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
