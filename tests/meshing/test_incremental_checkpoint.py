"""The update after an edit on the shipped checkpoint: sound where it matters.

The bound behind :mod:`splice_neural.meshing.incremental` (a sample whose edited-part
weight stays <= 0.005 changes by < 0.6 logits) is a property of the trained network, so
it is checked on the real one: the bundled sample chair at 64³, its seat and a leg
moved and scaled ×1.2 (scaling the seat is the edit that reaches farthest).
``benchmarks/meshing.py`` runs all edits, on the v2 checkpoint and on real chair
partnet_3223 too.
"""

from __future__ import annotations

import numpy as np
import pytest

from splice_core.samples import sample_shape
from splice_neural.decoding import decode_mesh, load_model, make_backend
from splice_neural.metrics.iou import iou
from tests.meshing.edit_cases import edited

pytestmark = pytest.mark.slow

SURFACE_BAND = 0.6


@pytest.fixture(scope="module")
def shipped():
    return make_backend("eager", model=load_model(), device="cpu")


@pytest.fixture(scope="module")
def sample(shipped):
    shape = sample_shape("chair")
    return shape, decode_mesh(shape, shipped, resolution=64)


@pytest.mark.parametrize("label, op", [("seat", "scale"), ("seat", "move"), ("leg", "move"), ("leg", "scale")])
def test_update_on_the_shipped_checkpoint(shipped, sample, one_torch_thread, label: str, op: str) -> None:
    shape, before = sample
    index = next(i for i, p in enumerate(shape.parts) if p.label == label)
    after = edited(shape, op, index)
    full = decode_mesh(after, shipped, resolution=64)
    # full_share=1: always update, even where a full decode would be cheaper (the seat).
    update = decode_mesh(after, shipped, resolution=64, previous=before, previous_shape=shape, full_share=1.0)
    a, b = full.grid.volume > 0, update.grid.volume > 0
    assert iou(a, b) >= 0.999
    assert not ((a != b) & (np.abs(full.grid.volume) >= SURFACE_BAND)).any()
    assert update.grid_queries < full.grid_queries


@pytest.mark.parametrize("label, updated", [("seat", False), ("leg", True)])
def test_an_update_that_would_not_pay_decodes_in_full(shipped, sample, one_torch_thread, label, updated) -> None:
    # The seat's weight reaches about half of the surface samples, a leg's a few percent.
    shape, before = sample
    index = next(i for i, p in enumerate(shape.parts) if p.label == label)
    after = edited(shape, "move", index)
    full = decode_mesh(after, shipped, resolution=64)
    chosen = decode_mesh(after, shipped, resolution=64, previous=before, previous_shape=shape, full_share=0.3)
    assert (chosen.grid_queries < full.grid_queries) == updated
    if not updated:  # a full decode, sample for sample
        np.testing.assert_array_equal(chosen.grid.volume, full.grid.volume)
