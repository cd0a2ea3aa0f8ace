"""The right-input front end: events (or the right gray frame) -> the stereo net's right tensor.

One vocabulary and one object serve training, :class:`~evstereo.pipeline.StereoPipeline`,
evaluation and the classical matchers:

* :data:`RightInputKind`: ``"gray"`` (the right sensor's gray frame), ``"voxel"`` (the voxel
  grid fed directly) or ``"recon"`` (an image reconstructed from the voxel grid), with
  :data:`MODALITY_OF` giving the stereo net's modality kind of each;
* :class:`ModelInputs`: what a model takes, read from its card (:meth:`ModelInputs.from_card`)
  or from a training run's data config (:meth:`ModelInputs.from_config`);
* :class:`RightInput`: built from a :class:`ModelInputs`, it holds the reconstructor and is the
  only code that turns voxel grids (with their history windows) or event streams into the net's
  ``(N, C_r, H, W)`` right input.

Examples:
    >>> import torch
    >>> front = RightInput(ModelInputs(right="voxel", num_bins=3))
    >>> front(
    ...     {"left": torch.rand(1, 3, 8, 8), "right_voxel": torch.zeros(1, 3, 8, 8)}
    ... )[1].shape
    torch.Size([1, 3, 8, 8])
"""

from evstereo.inputs.front_end import RightInput, event_windows, image_tensor
from evstereo.inputs.model_inputs import (
    MODALITY_OF,
    RIGHT_INPUTS,
    InputsConfig,
    ModelInputs,
    RightInputKind,
    check_right_input,
    recon_weights_tag,
    right_input_label,
    right_input_of_modality,
    right_key,
    right_modality,
)
from evstereo.inputs.stream import RightStream

__all__ = [
    "MODALITY_OF",
    "RIGHT_INPUTS",
    "InputsConfig",
    "ModelInputs",
    "RightInput",
    "RightInputKind",
    "RightStream",
    "check_right_input",
    "event_windows",
    "image_tensor",
    "recon_weights_tag",
    "right_input_label",
    "right_input_of_modality",
    "right_key",
    "right_modality",
]
