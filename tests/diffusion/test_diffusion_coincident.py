"""Near-identical parts on top of each other are counted; neighbours and different parts are not."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from splice_core.gaussian import Gaussian
from splice_core.part import Part
from splice_core.shape import PartShape
from splice_neural.diffusion.coincident import coincide, coincident_pairs

LATENT = 8


def spindle(x: float, z: float = 0.0, thickness: float = 0.015) -> Part:
    g = Gaussian(center=(x, 0.2, z), radii=(thickness, 0.07, thickness), rotation=np.eye(3))
    return Part(z=np.zeros(LATENT, np.float32), g=g)


def test_a_part_drawn_twice_coincides_and_neighbours_do_not():
    shape = PartShape(parts=[spindle(0.0), spindle(0.005), spindle(0.06), spindle(0.0, thickness=0.04)])
    assert coincide(shape, 0, 1)
    assert not coincide(shape, 0, 2)  # 4 σ apart: a row of spindles, as real chairs have
    assert not coincide(shape, 0, 3)  # same place, 2.7× thicker: another part
    assert coincident_pairs(shape) == [(0, 1)]


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-0.3, 0.3), min_size=2, max_size=6))
def test_coinciding_is_symmetric(xs):
    shape = PartShape(parts=[spindle(x) for x in xs])
    for i in range(len(xs)):
        for j in range(len(xs)):
            if i != j:
                assert coincide(shape, i, j) == coincide(shape, j, i)


def test_the_well_formed_check_refuses_a_cluster_before_decoding():
    from splice_backends.proxy import GaussianBoxBackend
    from splice_neural.diffusion import WellFormedCheck

    class NoDecoding:
        def field(self, *args, **kwargs):
            raise AssertionError("a crowded shape is refused before it is decoded")

    cluster = PartShape(parts=[spindle(0.0), spindle(0.004), spindle(0.008), spindle(0.1)])
    assert len(coincident_pairs(cluster)) == 3
    assert not WellFormedCheck(NoDecoding(), resolution=24)(cluster)
    # One pair is allowed (real shapes have up to one); these four touch, so the mesh is one piece.
    row = PartShape(parts=[spindle(0.0), spindle(0.004), spindle(0.03), spindle(0.06)])
    assert len(coincident_pairs(row)) == 1
    assert WellFormedCheck(GaussianBoxBackend(), resolution=24)(row)
    assert WellFormedCheck(NoDecoding(), resolution=24, max_coincident_pairs=0)(row) is False
