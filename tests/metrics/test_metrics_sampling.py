import numpy as np
import pytest
import trimesh

from splice_neural.metrics import face_areas, sample_surface, sample_surface_with_faces

# two triangles in z=0 with areas 0.5 and 1.5
VERTS = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 0, 0], [8, 0, 0], [5, 1, 0.0]])
FACES = np.array([[0, 1, 2], [3, 4, 5]])


def test_face_areas():
    np.testing.assert_allclose(face_areas(VERTS, FACES), [0.5, 1.5])


def test_deterministic_and_seeded():
    a = sample_surface((VERTS, FACES), 100, seed=7)
    b = sample_surface((VERTS, FACES), 100, seed=7)
    c = sample_surface((VERTS, FACES), 100, seed=8)
    assert a.shape == (100, 3) and a.dtype == np.float64
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    mesh = trimesh.Trimesh(VERTS, FACES, process=False)
    assert np.array_equal(sample_surface(mesh, 100, seed=7), a)


def test_area_weighting_and_points_on_faces():
    pts, fi = sample_surface_with_faces((VERTS, FACES), 20000, seed=0)
    assert np.mean(fi == 1) == pytest.approx(0.75, abs=0.015)
    assert np.all(pts[:, 2] == 0)
    small = pts[fi == 0]
    assert np.all(small[:, 0] >= 0) and np.all(small[:, 1] >= 0)
    assert np.all(small[:, 0] + small[:, 1] <= 1 + 1e-12)
    big = pts[fi == 1]  # inside triangle (5,0)-(8,0)-(5,1): x>=5, y>=0, (x-5)/3 + y <= 1
    assert np.all(big[:, 0] >= 5) and np.all(big[:, 1] >= 0)
    assert np.all((big[:, 0] - 5) / 3 + big[:, 1] <= 1 + 1e-12)
    # uniform inside a triangle: mean is the centroid
    np.testing.assert_allclose(small.mean(0)[:2], [1 / 3, 1 / 3], atol=0.01)


def test_zero_area_faces_are_never_drawn():
    verts = np.vstack([VERTS, [[0, 0, 0]]])
    faces = np.array([[6, 6, 0], [0, 1, 2], [0, 0, 1]])
    _, fi = sample_surface_with_faces((verts, faces), 500, seed=0)
    assert np.all(fi == 1)


def test_errors():
    with pytest.raises(ValueError):
        sample_surface((VERTS, FACES), 0)
    with pytest.raises(ValueError):
        sample_surface((VERTS, np.array([[0, 0, 1]])), 5)
    with pytest.raises(TypeError):
        sample_surface(42, 5)
