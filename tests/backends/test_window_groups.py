"""Decoder calls split by the parts in reach (a decoder with an attention window)."""

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from splice_backends.eager import EagerBackend
from splice_backends.torchscript import TorchScriptBackend
from splice_backends.window_groups import reach_boxes, window_groups
from splice_core import InvalidValueError
from splice_core.gaussian import Gaussian
from splice_core.part import Part
from splice_core.shape import PartShape
from tests.strategies import DIM_Z
from tests.tiny_models import tiny_model

WINDOW = 2.5


def _scattered_parts(count: int, seed: int) -> list[Part]:
    """Small turned parts spread over the decoding box, so each reaches only part of it."""
    rng = np.random.default_rng(seed)
    parts = []
    for k in range(count):
        q = rng.normal(size=4)
        gaussian = Gaussian.from_quaternion(rng.uniform(-0.4, 0.4, 3), rng.uniform(0.02, 0.06, 3), q / np.linalg.norm(q))
        parts.append(Part(z=rng.normal(size=DIM_Z).astype(np.float32), g=gaussian, label=f"p{k}"))
    return parts


def _mahalanobis_sq(part: Part, points: np.ndarray) -> np.ndarray:
    local = (points - part.g.center) @ part.g.rotation / part.g.radii
    return (local**2).sum(-1)


@settings(max_examples=25, deadline=None)
@given(st.integers(1, 9), st.integers(0, 10_000), st.integers(1, 6), st.integers(1, 400))
def test_groups_cover_every_point_once_and_keep_every_part_in_reach(count, seed, tiles, min_points):
    parts = _scattered_parts(count, seed)
    points = np.random.default_rng(seed + 1).uniform(-0.55, 0.55, (700, 3))
    groups = window_groups(points, reach_boxes(parts, WINDOW), tiles=tiles, min_points=min_points)
    rows = np.concatenate([r for r, _ in groups])
    assert np.array_equal(np.sort(rows), np.arange(len(points)))  # each point exactly once
    for r, kept in groups:
        assert kept.size >= 1 and np.all(np.diff(kept) > 0) and np.all(np.diff(r) > 0)
        for k, part in enumerate(parts):
            if k not in kept:  # a part left out has no point of the group inside its window
                assert np.all(_mahalanobis_sq(part, points[r]) >= WINDOW**2)


def test_small_groups_are_merged_and_tiles_split_the_parts():
    parts = _scattered_parts(8, seed=3)
    points = np.random.default_rng(0).uniform(-0.55, 0.55, (5000, 3))
    reach = reach_boxes(parts, WINDOW)
    split = window_groups(points, reach, tiles=4, min_points=1)
    assert len(split) > 2 and np.mean([len(kept) for _, kept in split]) < len(parts)
    merged = window_groups(points, reach, tiles=4, min_points=len(points) + 1)
    assert len(merged) == 1  # all small: one group with every part any of them keeps
    assert window_groups(points, reach[:1])[0][1].tolist() == [0]
    assert window_groups(points[:0], reach)[0][0].size == 0


@pytest.fixture(scope="module")
def model():
    network = tiny_model(seed=5, latent_dim=DIM_Z, attention_local_features=True, attention_window=WINDOW)
    with torch.no_grad():  # logits of several units, so that differences would show
        network.decoder.occupancy_mlp[-1].weight.mul_(30.0)
        for block in network.decoder.blocks:
            block.attention.null_value.normal_(0.0, 1.0)
    return network


@pytest.fixture(scope="module", params=[EagerBackend, TorchScriptBackend], ids=["eager", "torchscript"])
def backends(request, model):
    whole = request.param(model, device="cpu", window_tiles=0)
    split = request.param(model, device="cpu")
    split.window_min_points = 16  # many groups
    return whole, split


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_a_split_call_decodes_as_one_call_with_every_part(backends, seed):
    whole, split = backends
    shape = PartShape(parts=_scattered_parts(7, seed))
    points = np.random.default_rng(seed).uniform(-0.55, 0.55, (3000, 3)).astype(np.float32)
    assert split.window_tiles > 0 and split.embed(shape).reach is not None
    assert len(window_groups(points, split.embed(shape).reach, split.window_tiles, 16)) > 2
    logits, attention = whole.occupancy(whole.embed(shape), points, with_attention=True)
    again, again_attention = split.occupancy(split.embed(shape), points, with_attention=True)
    assert np.abs(logits - again).max() <= 1e-5
    assert np.abs(attention - again_attention).max() <= 1e-6
    assert np.ptp(logits) > 0.2 and attention.max() > 0.1  # the parts show, so agreement means something


def test_window_tiles_needs_a_window_and_a_count():
    with pytest.raises(InvalidValueError, match="needs a decoder with an attention window"):
        EagerBackend(tiny_model(seed=0), device="cpu", window_tiles=4)
    with pytest.raises(InvalidValueError, match="window_tiles must be"):
        EagerBackend(tiny_model(seed=0, attention_window=WINDOW), device="cpu", window_tiles=-1)
    plain = EagerBackend(tiny_model(seed=0, latent_dim=DIM_Z), device="cpu")
    assert plain.window_tiles == 0
    assert plain.embed(PartShape(parts=_scattered_parts(2, 0))).reach is None
