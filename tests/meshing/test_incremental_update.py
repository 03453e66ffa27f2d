"""The update after an edit equals a full re-decode where the edited parts carry attention.

With a tiny random network (fast; its field is arbitrary, so these check the mechanism):
every sample where the update's logit differs from the full re-decode's lies where the
edited part's weight stays at or below the bound, before and after the edit, and the two
meshes agree (IoU >= 0.999, no sign flip away from the surface band). Whether a trained
network's logits then change little enough is measured on the shipped checkpoint in
``test_incremental_checkpoint.py`` and ``benchmarks/meshing.py``.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from splice_backends.eager import EagerBackend
from splice_core.samples import geometric_chair
from splice_neural.decoding import decode_mesh
from splice_neural.meshing.field import evaluate_field
from splice_neural.meshing.incremental import DEFAULT_WEIGHT_BOUND, edit_columns
from splice_neural.metrics.iou import iou
from tests.meshing.edit_cases import EDITS, edited, partnet_3223, smallest_and_largest
from tests.strategies import DIM_Z, shapes
from tests.tiny_models import tiny_model

#: |logit| below which a sign flip counts as inside the surface band.
SURFACE_BAND = 0.6
#: Logit tolerance between two decodes of the same samples (batching changes float sums).
ATOL = 1e-3


@pytest.fixture(scope="module")
def backend() -> EagerBackend:
    return EagerBackend(tiny_model(seed=4, latent_dim=8, attention_local_features=True), device="cpu")


def weight_of(backend, shape, columns, spec) -> np.ndarray:
    """Summed attention of ``columns`` at every sample of ``spec`` (a dense query)."""
    points = spec.points(np.arange(spec.size))
    weights = evaluate_field(backend.field(shape), points, want_weights=True).part_weights
    return weights[:, list(columns)].sum(axis=1).reshape(spec.shape) if columns else np.zeros(spec.shape)


def check_update(backend, before_shape, after_shape, resolution: int = 32) -> tuple[int, int]:
    """Update vs full re-decode; returns (update queries, full queries). The update runs
    however much it re-queries (``full_share=1``): the mechanism is what is checked."""
    before = decode_mesh(before_shape, backend, resolution=resolution)
    full = decode_mesh(after_shape, backend, resolution=resolution)
    update = decode_mesh(
        after_shape, backend, resolution=resolution, previous=before, previous_shape=before_shape, full_share=1.0
    )
    spec = full.grid.spec
    columns = edit_columns(before_shape, after_shape)
    old = weight_of(backend, before_shape, columns.removed, spec)
    new = weight_of(backend, after_shape, columns.added, spec)
    both = full.grid.evaluated & update.grid.evaluated
    differs = both & (np.abs(full.grid.volume - update.grid.volume) > ATOL)
    assert not (differs & ((old > DEFAULT_WEIGHT_BOUND) | (new > DEFAULT_WEIGHT_BOUND))).any()
    a, b = full.grid.volume > 0, update.grid.volume > 0
    assert iou(a, b) >= 0.999
    assert not ((a != b) & (np.abs(full.grid.volume) >= SURFACE_BAND)).any()
    return update.grid_queries, full.grid_queries


@pytest.mark.parametrize("make_shape", [geometric_chair, partnet_3223], ids=["sample-chair", "partnet_3223"])
@pytest.mark.parametrize("op", list(EDITS))
@pytest.mark.parametrize("which", ["smallest", "largest"])
def test_update_matches_a_full_re_decode(backend, one_torch_thread, make_shape, op: str, which: str) -> None:
    shape = make_shape(dim_z=8)
    index = smallest_and_largest(shape)[which]
    queries, full = check_update(backend, shape, edited(shape, op, index))
    assert queries < full


@pytest.mark.parametrize("op, params", [("delete", {}), ("copy", {"offset": (0.1, 0.0, 0.0)})])
def test_deleting_or_copying_a_part_updates_too(backend, one_torch_thread, op: str, params: dict) -> None:
    chair = geometric_chair(dim_z=8)
    after = edited(chair, op, 2, **params)
    check_update(backend, chair, after)


@settings(max_examples=8)
@given(
    shape=shapes(min_parts=2, max_parts=5),
    choice=st.integers(0, 100),
    op=st.sampled_from(sorted(EDITS)),
)
def test_random_edits_of_random_shapes_match_a_full_re_decode(one_torch_thread, shape, choice: int, op: str) -> None:
    backend = EagerBackend(tiny_model(seed=5, latent_dim=DIM_Z), device="cpu")
    index = choice % len(shape)
    check_update(backend, shape, edited(shape, op, index), resolution=32)


@pytest.fixture(scope="module")
def windowed_backend() -> EagerBackend:
    """A tiny decoder with a 2.5 σ attention window and logits of several units."""
    model = tiny_model(seed=4, latent_dim=8, attention_local_features=True, attention_window=2.5)
    with torch.no_grad():
        model.decoder.occupancy_mlp[-1].weight.mul_(30.0)
    return EagerBackend(model, device="cpu")


@pytest.mark.parametrize("make_shape", [geometric_chair, partnet_3223], ids=["sample-chair", "partnet_3223"])
@pytest.mark.parametrize("op", list(EDITS))
@pytest.mark.parametrize("which", ["smallest", "largest"])
def test_a_windowed_decoder_updates_in_one_sampler_run(
    windowed_backend, one_torch_thread, monkeypatch, make_shape, op: str, which: str
) -> None:
    """With a window the seeds are the whole region (no fill): the sampler runs once and
    the update still matches a full re-decode."""
    import splice_neural.meshing.mesh as mesh_module

    runs = []
    sampler = mesh_module.coarse_to_fine_logits
    monkeypatch.setattr(mesh_module, "coarse_to_fine_logits", lambda *a, **k: runs.append(1) or sampler(*a, **k))
    shape = make_shape(dim_z=8)
    index = smallest_and_largest(shape)[which]
    queries, full = check_update(windowed_backend, shape, edited(shape, op, index))
    assert queries < full
    assert len(runs) == 3  # the decode before, the full one, and the update's single run


@settings(max_examples=8, deadline=None)
@given(
    shape=shapes(min_parts=2, max_parts=5),
    choice=st.integers(0, 100),
    op=st.sampled_from(sorted(EDITS)),
)
def test_random_edits_match_a_full_re_decode_with_a_window_too(one_torch_thread, shape, choice: int, op: str) -> None:
    model = tiny_model(seed=5, latent_dim=DIM_Z, attention_local_features=True, attention_window=3.0)
    with torch.no_grad():
        model.decoder.occupancy_mlp[-1].weight.mul_(30.0)
    index = choice % len(shape)
    check_update(EagerBackend(model, device="cpu"), shape, edited(shape, op, index), resolution=32)
