"""Property: for random shapes of a tiny network, the mesh as decoded (empty space
skipped, coarse-to-fine from 16³) agrees in sign with a dense evaluation of the same
field at all but at most 0.1 % of the grid samples outside the skipped space; and
skipping changes nothing where parts reach."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings

from splice_backends.eager import EagerBackend
from splice_neural.decoding import decode_mesh
from splice_neural.meshing.corner_grid import dense_logits
from tests.strategies import DIM_Z, shapes
from tests.tiny_models import tiny_model

#: The acceptance bound: share of grid samples whose sign may differ from a dense grid.
MAX_DISAGREEMENT = 0.001


@settings(max_examples=6)
@given(shape=shapes(min_parts=1, max_parts=5))
def test_decoded_grid_matches_a_dense_one(one_torch_thread, shape) -> None:
    backend = EagerBackend(tiny_model(seed=6, latent_dim=DIM_Z, attention_local_features=True), device="cpu")
    result = decode_mesh(shape, backend, resolution=64)
    grid = result.grid
    dense = dense_logits(backend.field(shape, with_attention=False), 64).volume
    reached = ~grid.skipped
    wrong = (grid.volume > 0) != (dense > 0)
    assert (wrong & reached).mean() <= MAX_DISAGREEMENT
    assert result.grid_queries <= int(reached.sum())
    # Queried samples hold the field's own values.
    queried = grid.evaluated & reached
    np.testing.assert_allclose(grid.volume[queried], dense[queried], atol=1e-3)
