"""Events: the container, file readers and writers, representations and warps."""

from evstereo.events.container import STRUCTURED_DTYPE, Events

__all__ = ["STRUCTURED_DTYPE", "Events"]
