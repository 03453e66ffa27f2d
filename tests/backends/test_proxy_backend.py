import attrs
import numpy as np

from splice_backends.proxy import GaussianBoxBackend
from splice_core.samples import geometric_chair
from splice_neural.decoding import decode_mesh


def test_boxes_come_back_from_box_gaussians():
    shape = geometric_chair()
    field = GaussianBoxBackend().field(shape)
    seat = shape[0].g
    inside = seat.center[None] + np.array([[0.0, 0.0, 0.0], [0.2, 0.0, 0.2]])
    outside = seat.center[None] + np.array([[0.0, 0.04, 0.1], [0.3, 0.0, 0.0]])
    logits, weights = field(np.vstack([inside, outside]).astype(np.float32))
    assert np.all(logits[:2] > 0) and np.all(logits[2:] < 0)
    assert weights.shape == (4, len(shape))
    np.testing.assert_allclose(weights.sum(axis=1), 1.0, rtol=1e-5)
    assert np.argmax(weights[0]) == 0


def test_deleted_parts_get_no_weight_and_an_empty_shape_is_empty():
    shape = geometric_chair()
    shape = shape.replace_parts({0: attrs.evolve(shape[0], valid=False)})
    logits, weights = GaussianBoxBackend().field(shape)(np.zeros((3, 3), np.float32))
    assert np.all(weights[:, 0] == 0)
    empty = shape.replace_parts({i: attrs.evolve(p, valid=False) for i, p in enumerate(shape.parts)})
    logits, weights = GaussianBoxBackend().field(empty)(np.zeros((2, 3), np.float32))
    assert np.all(logits < 0) and np.all(weights == 0)


def test_decoded_faces_are_coloured_by_their_part():
    shape = geometric_chair()
    result = decode_mesh(shape, GaussianBoxBackend(), resolution=32)
    assert len(result.mesh.faces) > 0
    assert set(np.unique(result.face_part)) == set(range(len(shape)))
