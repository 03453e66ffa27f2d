"""Tests for the procedural part-segmented shape generator."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

from splice_neural.data.procedural import CATEGORIES, generate, generate_many
from splice_neural.data.procedural import _mesh as m
from splice_neural.data.procedural._sampling import category_rng
from splice_neural.data.segmented_mesh import SegmentedMesh

SEEDS = range(6)


def _part(mesh: SegmentedMesh, label: str) -> list[np.ndarray]:
    """(V_k, 3) vertices of every part with this label."""
    return [mesh.vertices[np.unique(mesh.part_faces(k))] for k, name in enumerate(mesh.part_labels) if name == label]


def _check_canonical(mesh: SegmentedMesh) -> None:
    lo, hi = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
    assert np.all(lo >= -0.5 - 1e-9) and np.all(hi <= 0.5 + 1e-9)
    assert abs((hi - lo).max() - 1.0) < 1e-6
    np.testing.assert_allclose((lo + hi) / 2, 0.0, atol=1e-9)


def _check_parts_closed(mesh: SegmentedMesh) -> None:
    for k, label in enumerate(mesh.part_labels):
        assert label
        part = trimesh.Trimesh(mesh.vertices, mesh.part_faces(k))  # merges like users will
        assert part.is_watertight, f"{mesh.source} part {k} ({label}) not watertight"
        assert part.is_winding_consistent, f"{mesh.source} part {k} ({label})"
        assert part.volume > 0, f"{mesh.source} part {k} ({label}) inside out"


# --- primitives ---------------------------------------------------------------------


@pytest.mark.parametrize(
    "piece",
    [
        m.box([0.1, 0.2, 0.3], [0.3, 0.1, 0.2], m.rotation_x(0.4)),
        m.bar([0, 0, 0], [0.3, 0.1, -0.2], 0.05, 0.03),
        m.cylinder([0, 0, 0], [0.0, 0.5, 0.2], 0.1),
        m.capsule([0, 0, 0], [0.4, 0.0, 0.0], 0.1),
        m.sphere([0.1, 0.1, 0.1], 0.2),
        m.cone([0, 0, 0], [0, 0, 0.4], 0.1),
        m.horizontal_loft(
            np.array([[0.1, 0.0, 0.1], [0.0, 0.5, 0.0]]),
            [m.rounded_rect_2d(0.1, 0.2, 0.03), m.rounded_rect_2d(0.2, 0.3, 0.05)],
        ),
        m.mirror_x(m.cone([0.1, 0, 0], [0.3, 0.2, 0.1], 0.05)),
    ],
)
def test_primitives_are_closed_and_outward(piece: m.Piece) -> None:
    mesh = trimesh.Trimesh(piece.vertices, piece.faces)
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume > 0
    assert len(mesh.vertices) == len(piece.vertices)  # no duplicate points to merge


def test_primitive_volumes_match_closed_forms() -> None:
    box = trimesh.Trimesh(*m.box([0, 0, 0], [0.2, 0.3, 0.4]))
    assert box.volume == pytest.approx(0.024)
    cyl = trimesh.Trimesh(*m.cylinder([0, 0, 0], [0, 1, 0], 0.1, sections=64))
    assert cyl.volume == pytest.approx(np.pi * 0.01, rel=0.01)


# --- API ----------------------------------------------------------------------------


def test_categories() -> None:
    assert CATEGORIES[:3] == ("chair", "table", "airplane")
    assert len(CATEGORIES) == 4


def test_unknown_category_names_known_ones() -> None:
    with pytest.raises(ValueError, match="chair.*table.*airplane"):
        generate("sofa", 0)
    with pytest.raises(ValueError, match="sofa"):
        generate_many("sofa", 3)  # raised at the call, not at the first next()


@pytest.mark.parametrize("seed", [-1, 1.5, True])
def test_bad_seed(seed: object) -> None:
    with pytest.raises(ValueError, match="seed"):
        generate("chair", seed)  # type: ignore[arg-type]


@pytest.mark.parametrize("category", CATEGORIES)
def test_deterministic(category: str) -> None:
    a, b = generate(category, 11), generate(category, 11)
    np.testing.assert_array_equal(a.vertices, b.vertices)
    np.testing.assert_array_equal(a.faces, b.faces)
    np.testing.assert_array_equal(a.face_part, b.face_part)
    assert a.part_labels == b.part_labels
    assert a.source == f"procedural:{category}:11" and a.category == category


@pytest.mark.parametrize("category", CATEGORIES)
def test_seeds_differ(category: str) -> None:
    shapes = [generate(category, s) for s in range(5)]
    for i in range(5):
        for j in range(i + 1, 5):
            a, b = shapes[i].vertices, shapes[j].vertices
            assert a.shape != b.shape or not np.allclose(a, b)


def test_category_streams_independent() -> None:
    draws = {c: category_rng(c, 3).random(4) for c in CATEGORIES}
    assert len({tuple(v) for v in draws.values()}) == len(CATEGORIES)


def test_generate_many() -> None:
    shapes = list(generate_many(None, 6, start_seed=10))
    assert [s.category for s in shapes] == [*CATEGORIES, *CATEGORIES[:2]]
    assert [s.source.rsplit(":", 1)[1] for s in shapes] == [str(s) for s in range(10, 16)]
    table = next(generate_many("table", 1, start_seed=4))
    np.testing.assert_array_equal(table.vertices, generate("table", 4).vertices)
    assert list(generate_many("lamp", 0)) == []


# Golden values pin the shapes across runs, machines and refactors. If you change a
# sampler or builder on purpose, every shape changes: update these numbers and say so.
GOLDEN = {
    "chair": (
        448,
        ("seat", "back", "leg", "leg", "leg", "leg", "stretcher", "stretcher", "arm", "arm"),
        [0.0, -42.406653, 1.562818, 18.372855, 25.859463, 24.383453],
    ),
    "table": (
        336,
        ("top", "leg", "leg", "leg", "leg", "apron", "apron", "apron", "apron"),
        [0.0, 8.55472, -0.0, 36.238415, 18.964201, 13.714061],
    ),
    "airplane": (
        980,
        ("fuselage", "wing", "wing", "horizontal_stabilizer", "horizontal_stabilizer", "tail_fin", "engine", "engine"),
        [-0.0, -34.210063, -7.232517, 13.516643, 3.281668, 42.129134],
    ),
    "lamp": (
        464,
        ("base", "stem", "shade"),
        [-0.0, -27.060174, -0.0, 2.944085, 33.363511, 2.944085],
    ),
}


def _fingerprint(mesh: SegmentedMesh) -> list[float]:
    """Six numbers that move when any vertex moves: per-axis sums of v and v**2."""
    v = mesh.vertices
    return [*v.sum(axis=0).round(6).tolist(), *(v**2).sum(axis=0).round(6).tolist()]


@pytest.mark.parametrize("category", CATEGORIES)
def test_golden(category: str) -> None:
    mesh = generate(category, 0)
    n_faces, labels, fingerprint = GOLDEN[category]
    assert len(mesh.faces) == n_faces
    assert mesh.part_labels == labels
    np.testing.assert_allclose(_fingerprint(mesh), fingerprint, atol=1e-5)


# --- geometry -----------------------------------------------------------------------


@pytest.mark.parametrize("category", CATEGORIES)
@pytest.mark.parametrize("seed", SEEDS)
def test_valid_canonical_closed(category: str, seed: int) -> None:
    mesh = generate(category, seed)
    _check_canonical(mesh)
    _check_parts_closed(mesh)
    assert 3 <= mesh.n_parts <= 20
    assert len(mesh.faces) <= 3000


@settings(max_examples=25, deadline=None)
@given(category=st.sampled_from(CATEGORIES), seed=st.integers(0, 2**32 - 1))
def test_any_seed_validates(category: str, seed: int) -> None:
    mesh = generate(category, seed)  # SegmentedMesh validates on construction
    _check_canonical(mesh)
    _check_parts_closed(mesh)


@pytest.mark.parametrize("category", CATEGORIES)
def test_small_parts_are_thick_enough(category: str) -> None:
    """Every piece's thinnest oriented-bbox side is >= 0.02 (64^3 voxels are 0.0156)."""
    from splice_neural.data.procedural import _MODULES

    sample, build = _MODULES[category]
    for seed in range(4):
        parts = build(sample(category_rng(category, seed)))
        points = np.concatenate([pc.vertices for p in parts for pc in p.pieces])
        scale = 1.0 / (points.max(axis=0) - points.min(axis=0)).max()
        for p in parts:
            for piece in p.pieces:
                _, extents = trimesh.bounds.oriented_bounds(piece.vertices)
                assert extents.min() * scale >= 0.02, (category, seed, p.label)


def _floor(mesh: SegmentedMesh) -> float:
    return float(mesh.vertices[:, 1].min())


@pytest.mark.parametrize("seed", range(12))
def test_chair_upright(seed: int) -> None:
    mesh = generate("chair", seed)
    (seat,) = _part(mesh, "seat")
    supports = _part(mesh, "leg") or _part(mesh, "wheel")
    assert len(supports) >= 3
    for v in supports:
        assert v[:, 1].min() == pytest.approx(_floor(mesh), abs=1e-9)  # on the floor
        assert v[:, 1].max() < seat[:, 1].max()  # not through the seat
        assert v[:, 1].mean() < seat[:, 1].min()  # below it
    back = np.concatenate(_part(mesh, "back") + _part(mesh, "back_post"))
    assert back[:, 1].max() == pytest.approx(mesh.vertices[:, 1].max())  # back is the top
    assert back[:, 2].mean() < seat[:, 2].mean()  # back at -z


@pytest.mark.parametrize("seed", range(12))
def test_table_upright(seed: int) -> None:
    mesh = generate("table", seed)
    (top,) = _part(mesh, "top")
    assert top[:, 1].max() == pytest.approx(mesh.vertices[:, 1].max())
    supports = _part(mesh, "leg") + _part(mesh, "foot")
    assert supports
    assert min(v[:, 1].min() for v in supports) == pytest.approx(_floor(mesh), abs=1e-9)


@pytest.mark.parametrize("seed", range(12))
def test_airplane_orientation(seed: int) -> None:
    mesh = generate("airplane", seed)
    (body,) = _part(mesh, "fuselage")
    wings = _part(mesh, "wing")
    assert len(wings) == 2
    span = np.ptp(np.concatenate(wings)[:, 0])
    assert span == pytest.approx(np.ptp(mesh.vertices[:, 0]))  # wings span along x ...
    assert span > 3 * np.ptp(body[:, 0])  # ... well beyond the fuselage
    assert np.ptp(body[:, 2]) > 0.9 * np.ptp(mesh.vertices[:, 2])  # fuselage along z
    assert np.ptp(body[:, 2]) > 5 * max(np.ptp(body[:, 0]), np.ptp(body[:, 1]))
    nose = body[np.argmax(body[:, 2])]
    assert abs(nose[0]) < 1e-9  # the nose is the fuselage's +z tip, on the axis
    assert sorted(w[:, 0].mean() > 0 for w in wings) == [False, True]  # one each side
    fins = _part(mesh, "tail_fin")
    assert fins and all(f[:, 1].mean() > body[:, 1].mean() for f in fins)
    assert all(f[:, 2].mean() < 0 for f in fins + _part(mesh, "horizontal_stabilizer"))
    assert len(_part(mesh, "engine")) in (0, 2, 4)


@pytest.mark.parametrize("seed", range(12))
def test_lamp_upright(seed: int) -> None:
    mesh = generate("lamp", seed)
    ground = _part(mesh, "base") + _part(mesh, "leg")
    assert min(v[:, 1].min() for v in ground) == pytest.approx(_floor(mesh), abs=1e-9)
    shades = _part(mesh, "shade")
    assert shades
    (base, *_) = _part(mesh, "base")
    assert all(s[:, 1].mean() > base[:, 1].mean() for s in shades)


def test_variety_of_structures() -> None:
    """Discrete options all occur within a few dozen seeds."""
    labels = {c: set() for c in CATEGORIES}
    counts = {c: set() for c in CATEGORIES}
    for c in CATEGORIES:
        for seed in range(40):
            mesh = generate(c, seed)
            labels[c] |= set(mesh.part_labels)
            counts[c].add(mesh.n_parts)
    assert {
        "seat",
        "back",
        "back_slat",
        "back_post",
        "back_rail",
        "leg",
        "stretcher",
        "arm",
        "column",
        "spoke",
        "wheel",
    } <= labels["chair"]
    assert {"top", "leg", "shelf", "column", "foot", "apron", "stretcher"} <= labels["table"]
    assert {"fuselage", "wing", "tail_fin", "horizontal_stabilizer", "engine"} <= labels["airplane"]
    assert {"base", "stem", "shade", "arm"} <= labels["lamp"]
    assert all(len(n) >= 4 for n in counts.values())
