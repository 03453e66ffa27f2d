"""The shipped diffusion model on the shipped autoencoder's codes: the bounds it must keep.

Measured on the shipped pair when it was trained (see the diffusion issue's closing
note); the bounds leave a margin over what was measured so that a retrained model that
is as good passes, and the collapse these tests were written against (radii shrinking
to 0.01, generated parts of radius 0.008) fails.
"""

from __future__ import annotations

import numpy as np
import pytest

from splice_core.samples import sample_shape
from splice_neural.diffusion import generate_shapes, load_diffusion, refine_shape
from splice_neural.diffusion.checkpoint import read_diffusion_config
from splice_neural.diffusion.conditioning import slot_tensor
from splice_neural.diffusion.tokens import shape_slots

#: Refine at t = 10 of the unedited sample chair: the largest centre shift (shape units),
#: the largest |log| radius change and the mean relative change of ``z``.
REFINE_T10_CENTER = 0.06
REFINE_T10_LOG_RADIUS = 0.25
REFINE_T10_CODE = 0.15
#: Generated parts may leave the training codes' ranges by at most these factors / margin.
RADIUS_FACTOR = 2.0
CENTER_MARGIN = 0.2


@pytest.fixture(scope="module")
def diffusion():
    return load_diffusion()


@pytest.fixture(autouse=True)
def _one_thread(one_torch_thread):
    """One thread: the shared CI machine has two cores."""


def test_token_round_trip_is_exact_on_the_encoded_sample(diffusion):
    shape = sample_shape("chair")
    config = diffusion.config
    z, g, valid = shape_slots(shape, config.max_parts, config.latent_dim)
    tokens = slot_tensor(diffusion, z, g, valid).double().numpy()
    z2, g2, valid2 = diffusion.scaling.from_tokens(tokens)
    assert np.array_equal(valid2, valid)
    np.testing.assert_allclose(z2, z, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(g2[valid], g[valid], rtol=1e-6, atol=1e-6)


def test_refine_at_t10_changes_an_unedited_shape_by_little(diffusion):
    shape = sample_shape("chair")
    refined = refine_shape(diffusion, shape, t=10, seed=0)
    pairs = list(zip(shape.parts, refined.parts, strict=True))
    shift = max(np.linalg.norm(a.g.center - b.g.center) for a, b in pairs)
    log_radius = max(np.abs(np.log(b.g.radii / a.g.radii)).max() for a, b in pairs)
    code = np.mean([np.linalg.norm(b.z - a.z) / np.linalg.norm(a.z) for a, b in pairs])
    assert shift <= REFINE_T10_CENTER, shift
    assert log_radius <= REFINE_T10_LOG_RADIUS, log_radius
    assert code <= REFINE_T10_CODE, code


def test_generated_parts_stay_in_the_training_ranges(diffusion):
    _, metadata = read_diffusion_config(diffusion_dir())
    ranges = metadata["training_codes"]
    category = "chair" if "chair" in diffusion.config.categories else None
    shapes = generate_shapes(diffusion, n=8, seed=0, steps=50, category=category)
    counts = [s.n_valid for s in shapes]
    assert all(1 <= c <= diffusion.config.max_parts for c in counts)
    assert np.mean([c >= 4 for c in counts]) >= 0.75, counts
    radii = np.concatenate([np.stack([p.g.radii for p in s.parts if p.valid]) for s in shapes])
    centers = np.concatenate([np.stack([p.g.center for p in s.parts if p.valid]) for s in shapes])
    low, high = ranges["radius"]
    assert radii.min() >= low / RADIUS_FACTOR and radii.max() <= high * RADIUS_FACTOR, (radii.min(), radii.max())
    low, high = ranges["center"]
    assert centers.min() >= low - CENTER_MARGIN and centers.max() <= high + CENTER_MARGIN
    rotations = [p.g.rotation for s in shapes for p in s.parts if p.valid]
    assert all(np.allclose(r @ r.T, np.eye(3), atol=1e-6) and np.linalg.det(r) > 0 for r in rotations)


def diffusion_dir():
    from splice_neural.bundled import DEFAULT_DIFFUSION_DIR

    return DEFAULT_DIFFUSION_DIR


def test_the_shipped_model_finds_the_sample_plausible_and_a_squashed_seat_not(diffusion):
    import attrs

    from splice_core.gaussian import Gaussian
    from splice_neural.diffusion.plausibility import part_residuals, plausible_parts

    shape = sample_shape("chair")
    seat = shape.labels.index("seat")
    part = shape.parts[seat]
    squashed = Gaussian(center=part.g.center, radii=part.g.radii * [1.0, 0.3, 1.0], rotation=part.g.rotation)
    edited = shape.replace_parts({seat: attrs.evolve(part, g=squashed)})
    assert part_residuals(diffusion, edited)[seat] > 3 * part_residuals(diffusion, shape)[seat]
    assert seat in plausible_parts(diffusion, shape) and seat not in plausible_parts(diffusion, edited)
    # the default refine then re-draws the squashed seat (its centre held) and holds the rest whole
    refined = refine_shape(diffusion, edited, t=100, seed=0, keep_positions=True, keep_plausible=True)
    assert refined.parts[seat] != edited.parts[seat]
    assert np.array_equal(refined.parts[seat].g.center, part.g.center)
    held = plausible_parts(diffusion, edited)
    assert all(refined.parts[i] == edited.parts[i] for i in held)
