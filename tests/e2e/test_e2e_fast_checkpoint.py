"""End to end on the shipped fast checkpoint: the default's encoder and codes, a distilled decoder."""

import numpy as np
import pytest
import torch

from splice_apps.cli.main import main
from splice_core import Editor, sample_shape
from splice_core.samples import bundled_sample_path
from splice_neural.bundled import FAST_CHECKPOINT_DIR
from splice_neural.decoding import load_model, make_backend
from splice_neural.metrics.iou import iou

#: The shipped pair on the sample chair at 48³: IoU 0.984 before the edits, 0.964 after
#: (0.992 / 0.975 with the fast decoder before its attention window; docs/training/README.md,
#: "The fast decoder"); the bound leaves room for float noise.
MIN_AGREEMENT_IOU = 0.95


@pytest.fixture(scope="module")
def models():
    assert (FAST_CHECKPOINT_DIR / "config.json").is_file(), "the fast checkpoint must ship with the package"
    return load_model("default"), load_model("fast")


def _occupied(model, shape, points):
    backend = make_backend("eager", model=model, device="cpu")
    logits, _ = backend.field(shape, with_attention=False)(points)
    return logits > 0


def _grid(resolution=48):
    axis = (np.arange(resolution) + 0.5) / resolution * 1.1 - 0.55
    return np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), -1).reshape(-1, 3).astype(np.float32)


def test_the_fast_checkpoint_shares_the_default_encoder_and_is_smaller(models):
    default, fast = models
    assert fast.config.latent_dim == default.config.latent_dim
    for part in ("encoder", "mixer"):
        ours, theirs = getattr(fast, part).state_dict(), getattr(default, part).state_dict()
        assert all(torch.equal(ours[name], theirs[name]) for name in theirs)
    count = lambda m: sum(p.numel() for p in m.decoder.parameters())  # noqa: E731
    assert count(fast) < 0.5 * count(default)


def test_the_fast_decoder_agrees_with_the_default_before_and_after_edits(models):
    default, fast = models
    editor = Editor(sample_shape("chair"))
    points = _grid()
    before = iou(_occupied(fast, editor.shape, points), _occupied(default, editor.shape, points))
    editor.apply("rotate", parts="back", axis=(0, 1, 0), degrees=90)
    editor.apply("move", parts="leg", offset=(0.0, -0.05, 0.0))
    after = iou(_occupied(fast, editor.shape, points), _occupied(default, editor.shape, points))
    assert before >= MIN_AGREEMENT_IOU and after >= MIN_AGREEMENT_IOU


def test_cli_decodes_with_the_fast_checkpoint_by_name(tmp_path):
    out = tmp_path / "chair.glb"
    sample = str(bundled_sample_path("chair"))
    assert main(["decode", sample, "--checkpoint", "fast", "--out", str(out), "--resolution", "48"]) == 0
    assert out.stat().st_size > 0
