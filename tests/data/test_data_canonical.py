"""Canonical frame and the PSB orientation table."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from splice_data_testlib import REAL_DATA, boxes_mesh

from splice_neural.data.canonical import canonical_matrix, canonicalize, load_canonical
from splice_neural.data.psb_orientation import PSB_ORIENTATION, axes_matrix, psb_rotation


def test_canonicalize_centres_and_scales():
    mesh = boxes_mesh([((1, 2, 3), (3, 3, 4)), ((1, 3, 3), (1.5, 6, 3.5))])
    out = canonicalize(mesh)
    lo, hi = out.bounds()
    np.testing.assert_allclose((lo + hi) / 2, 0, atol=1e-12)
    assert np.isclose((hi - lo).max(), 1.0)
    assert np.all(lo >= -0.5 - 1e-12) and np.all(hi <= 0.5 + 1e-12)
    # rotation first, then normalisation: z-up box becomes y-up
    rot = axes_matrix("x z -y")
    flat = canonicalize(boxes_mesh([((0, 0, 0), (2, 1, 4))]), rot)
    extent = np.ptp(flat.vertices, axis=0)
    np.testing.assert_allclose(extent, [0.5, 1.0, 0.25])
    m = canonical_matrix(mesh, rot)
    np.testing.assert_allclose(m[:3, :3] @ m[:3, :3].T, np.eye(3) * (m[0, :3] @ m[0, :3]))


def test_orientation_table_is_rotations_and_covers_real_psb_ids():
    for psb_id in PSB_ORIENTATION:
        r = psb_rotation(psb_id)
        np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
        assert np.isclose(np.linalg.det(r), 1.0)
    with open(f"{REAL_DATA}/index.csv", newline="") as f:
        ids = {int(r["orig_id"]) for r in csv.DictReader(f) if r["source"] == "psb"}
    assert ids == set(PSB_ORIENTATION)
    with pytest.raises(ValueError, match="det"):
        axes_matrix("x y -z")


def test_real_psb_chair_is_upright_and_faces_plus_z():
    """psb_101 lies on its side in the raw file; canonical: back up and at -z."""
    mesh = load_canonical(f"{REAL_DATA}/chair/train/psb_101.npz")
    v = mesh.vertices
    lo, hi = mesh.bounds()
    np.testing.assert_allclose((lo + hi) / 2, 0, atol=1e-9)
    assert np.isclose((hi - lo).max(), 1.0)
    top = v[v[:, 1] > hi[1] - 0.2]  # backrest region
    assert (hi - lo)[1] == (hi - lo).max()  # tallest along y
    assert top[:, 2].mean() < v[:, 2].mean() - 0.1  # backrest behind the seat


def test_render_points_and_sheet():
    from splice_neural.data.render import contact_sheet, render_points

    pts = np.random.default_rng(0).uniform(-0.4, 0.4, (200, 3))
    tiles = [
        render_points(pts, np.arange(200) % 3, None, view, 40, title="t")
        for view in ("front", "side", "top", "three_quarter")
    ]
    sheet = contact_sheet(tiles, 2)
    assert sheet.size == (80, 80)
    colours = np.asarray(sheet).reshape(-1, 3)
    assert len(np.unique(colours, axis=0)) > 2  # something was drawn in part colours
