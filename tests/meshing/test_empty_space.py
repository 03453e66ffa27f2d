"""Space no part reaches is not asked about: the union of the parts' grown ellipsoids."""

from __future__ import annotations

import attrs
import numpy as np

from splice_backends.eager import EagerBackend
from splice_core.backend import DECODING_BOX, EMPTY_LOGIT
from splice_core.samples import geometric_chair
from splice_neural.decoding import decode_mesh
from splice_neural.meshing.corner_grid import GridSpec
from splice_neural.meshing.empty_space import EMPTY_MARGIN, EMPTY_SIGMAS, empty_space, reachable
from tests.tiny_models import tiny_model


class Counting:
    """A field that counts the points it is asked for."""

    def __init__(self, field):
        self.field, self.asked = field, 0

    def __call__(self, points):
        self.asked += len(points)
        return self.field(points)


def test_reachable_is_the_union_of_the_grown_ellipsoids() -> None:
    spec = GridSpec(bounds=DECODING_BOX, resolution=24)
    chair = geometric_chair(dim_z=8)
    points = spec.points(np.arange(spec.size))
    expected = np.zeros(spec.size, bool)
    for part in chair.parts:
        local = (points - part.g.center) @ part.g.rotation / (EMPTY_SIGMAS * part.g.radii + EMPTY_MARGIN)
        expected |= np.einsum("nk,nk->n", local, local) <= 1.0
    np.testing.assert_array_equal(reachable(spec, chair), expected.reshape(spec.shape))
    np.testing.assert_array_equal(empty_space(spec, chair), ~expected.reshape(spec.shape))
    assert 0 < expected.mean() < 1


def test_deleted_parts_reach_nothing() -> None:
    spec = GridSpec(bounds=DECODING_BOX, resolution=16)
    chair = geometric_chair(dim_z=8)
    without_back = chair.replace_parts({1: attrs.evolve(chair.parts[1], valid=False)})
    assert (reachable(spec, without_back) <= reachable(spec, chair)).all()
    assert reachable(spec, without_back).sum() < reachable(spec, chair).sum()


def test_decode_mesh_asks_nothing_in_empty_space() -> None:
    backend = EagerBackend(tiny_model(seed=2), device="cpu")
    chair = geometric_chair(dim_z=8)
    skipped = decode_mesh(chair, backend, resolution=32, method="dense")
    everything = decode_mesh(chair, backend, resolution=32, method="dense", skip_empty=False)
    empty = empty_space(skipped.grid.spec, chair)
    assert everything.grid_queries == skipped.grid.spec.size
    assert skipped.grid_queries == int((~empty).sum())
    np.testing.assert_array_equal(skipped.grid.skipped, empty)
    np.testing.assert_array_equal(skipped.grid.volume[empty], EMPTY_LOGIT)
    np.testing.assert_allclose(skipped.grid.volume[~empty], everything.grid.volume[~empty], atol=1e-4)
