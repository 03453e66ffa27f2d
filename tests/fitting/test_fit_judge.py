"""The mesh judge keeps, part by part, the codes that bring the mesh closer to the surface."""

import numpy as np

from splice_backends.proxy import BOX_HALF_EXTENT_SIGMAS, GaussianBoxBackend
from splice_core.gaussian import Gaussian
from splice_core.part import Part
from splice_core.shape import PartShape
from splice_neural.fit_judge import judge_by_mesh
from tests.box_records import box_record, translation

SEAT = ((0.5, 0.08, 0.4), (0.0, 0.1, 0.0))
POST = ((0.08, 0.3, 0.08), (0.0, -0.09, 0.0))


def _shape(seat_shift=0.0, post_shift=0.0) -> PartShape:
    """The stool drawn by the proxy backend: each part the box its Gaussian describes."""
    parts = []
    for label, (extents, centre), shift in (("seat", SEAT, seat_shift), ("post", POST, post_shift)):
        radii = np.asarray(extents) / 2.0 / BOX_HALF_EXTENT_SIGMAS
        pose = Gaussian(center=np.asarray(centre) + [shift, 0.0, 0.0], radii=radii, rotation=np.eye(3))
        parts.append(Part(z=np.zeros(4, np.float32), g=pose, label=label))
    return PartShape(parts=parts)


def _truth():
    record = box_record([("seat", SEAT[0], translation(SEAT[1])), ("post", POST[0], translation(POST[1]))])
    return np.asarray(record.surface_points, np.float64), np.asarray(record.surface_part)


def test_each_part_keeps_the_code_that_fits_it_better():
    truth, part = _truth()
    backend = GaussianBoxBackend()
    encoder, fitted = _shape(seat_shift=0.06), _shape(post_shift=0.06)  # each right where the other is wrong
    verdict = judge_by_mesh(backend, encoder, fitted, truth, part)
    assert verdict.choice == "partly" and verdict.fitted_parts == (0,)
    assert verdict.shape.parts[0] is fitted.parts[0] and verdict.shape.parts[1] is encoder.parts[1]
    assert verdict.distances["partly"] < 0.5 * min(verdict.distances["encoder"], verdict.distances["fitted"])


def test_a_better_fit_is_kept_whole_and_a_worse_or_equal_one_refused():
    truth, part = _truth()
    backend = GaussianBoxBackend()
    better = judge_by_mesh(backend, _shape(seat_shift=0.06, post_shift=0.04), _shape(), truth, part)
    assert better.choice == "fitted" and better.fitted_parts == (0, 1)
    worse = judge_by_mesh(backend, _shape(), _shape(seat_shift=0.06, post_shift=0.04), truth, part)
    assert worse.choice == "encoder" and worse.fitted_parts == () and "partly" not in worse.distances
    same = _shape()
    tie = judge_by_mesh(backend, same, _shape(), truth, part)
    assert tie.choice == "encoder" and tie.shape is same
