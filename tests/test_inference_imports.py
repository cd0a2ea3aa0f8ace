"""Inference stays free of training: loading a shipped model imports no trainer, no TensorBoard
and no torchvision Python package (whose import pulls in torch's compiler stack)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from evstereo.pipeline import shipped_stereo_path

FORBIDDEN = (
    "evstereo.train",
    "evstereo.recon.training",
    "evstereo.runs",
    "tensorboard",
    "torch.utils.tensorboard",
    "torchvision",
    "torch._dynamo",
)

PROBE = """
import json, sys
from evstereo.pipeline import StereoPipeline
pipe = StereoPipeline.load("default")
print(json.dumps({"loaded": sorted(m for m in FORBIDDEN if m in sys.modules),
                  "net": pipe.net.config.name}))
"""


@pytest.mark.skipif(not shipped_stereo_path("default").is_file(), reason="no default model ships")
def test_loading_the_default_model_imports_no_training_code():
    code = f"FORBIDDEN = {FORBIDDEN!r}\n{PROBE}"
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=600, check=True
    )
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert report["loaded"] == []
    assert report["net"] in ("aanet", "deeppruner")


def test_the_inference_modules_import_nothing_from_train():
    code = (
        "import sys, evstereo.pipeline, evstereo.eval, evstereo.inputs\n"
        "print(sorted(m for m in sys.modules if m.startswith(('evstereo.train', 'evstereo.runs'))))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=600, check=True
    )
    assert done.stdout.strip().splitlines()[-1] == "[]"
