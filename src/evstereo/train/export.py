"""Final weights of a stereo run: re-exports of :mod:`evstereo.stereo.weights`, where saving,
loading and exporting stereo weights with their model card live (below the trainers, so that
prediction and evaluation need no training code)."""

from evstereo.stereo.weights import (
    CARD_KEYS,
    RECON_WEIGHTS_NAME,
    WEIGHTS_NAME,
    architecture_of,
    card_path,
    export_weights,
    load_stereo_weights,
    own_recon_weights,
    read_card,
    save_stereo_weights,
)

__all__ = [
    "CARD_KEYS",
    "RECON_WEIGHTS_NAME",
    "WEIGHTS_NAME",
    "architecture_of",
    "card_path",
    "export_weights",
    "load_stereo_weights",
    "own_recon_weights",
    "read_card",
    "save_stereo_weights",
]
