import attrs
import numpy as np
import pytest
from hypothesis import given

from splice_core import Gaussian, InvalidValueError, Part, PartIndexError, PartShape, batch_shapes
from tests.strategies import DIM_Z, box_part, shapes, small_chair


def good_gaussian(**overrides):
    fields = {"center": (0, 0, 0), "radii": (0.1, 0.2, 0.3), "rotation": np.eye(3)}
    fields.update(overrides)
    return Gaussian(**fields)


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"center": (0, np.nan, 0)}, "center: contains NaN"),
        ({"center": (0, np.inf, 0)}, "center: contains NaN or infinite"),
        ({"center": (0, 0)}, r"center: expected shape \(3,\)"),
        ({"radii": (0.1, 0.0, 0.1)}, "radii: must be positive"),
        ({"rotation": np.diag([1.0, 1.0, -1.0])}, "rotation: must be orthonormal and right-handed"),
        ({"rotation": np.eye(3) * 1.1}, "rotation: must be orthonormal"),
        ({"rotation": np.eye(2)}, r"rotation: expected shape \(3, 3\)"),
        ({"center": "abc"}, "center: cannot convert"),
    ],
)
def test_gaussian_rejects_bad_values_naming_the_field(overrides, message):
    with pytest.raises(InvalidValueError, match=message):
        good_gaussian(**overrides)


def test_gaussian_is_immutable_and_arrays_read_only():
    g = good_gaussian()
    with pytest.raises(attrs.exceptions.FrozenInstanceError):
        g.center = np.zeros(3)
    with pytest.raises(ValueError, match="read-only"):
        g.center[0] = 1.0


def test_input_arrays_are_copied_not_aliased():
    center = np.zeros(3)
    g = good_gaussian(center=center)
    center[0] = 5.0
    assert g.center[0] == 0.0


def test_gaussian_quaternion_and_packing():
    g = Gaussian.from_quaternion((1, 2, 3), (0.1, 0.2, 0.3), (0.0, 0.0, 0.0, 2.0))  # 180° about z
    np.testing.assert_allclose(g.rotation @ [1, 0, 0], [-1, 0, 0], atol=1e-12)
    assert Gaussian.from_packed(g.pack()) == g
    np.testing.assert_allclose(g.covariance, g.rotation @ np.diag(g.radii**2) @ g.rotation.T)


def test_part_validation():
    with pytest.raises(InvalidValueError, match="Part.z: contains NaN"):
        Part(z=[0.0, np.nan], g=good_gaussian())
    with pytest.raises(InvalidValueError, match="Part.z: expected a non-empty 1-D"):
        Part(z=np.zeros((2, 2)), g=good_gaussian())
    with pytest.raises(InvalidValueError, match="Part.g: expected a Gaussian"):
        Part(z=[0.0], g="pose")
    part = Part(z=[1, 2], g=good_gaussian(), label="leg")
    assert part.z.dtype == np.float32 and part.valid and part.label == "leg"


def test_shape_rejects_mixed_latent_sizes_and_non_parts():
    with pytest.raises(InvalidValueError, match="latent codes must share one size"):
        PartShape(parts=[Part(z=[0.0], g=good_gaussian()), Part(z=[0.0, 1.0], g=good_gaussian())])
    with pytest.raises(InvalidValueError, match=r"parts\[0\]"):
        PartShape(parts=["leg"])


def test_index_errors_name_the_range():
    shape = small_chair()
    with pytest.raises(PartIndexError, match="part index 7 out of range: the shape has 4 parts"):
        shape[7]
    assert shape[-1] is shape.parts[3]


def test_replace_shares_untouched_parts():
    shape = small_chair()
    edited = shape.replace_parts({1: box_part((0, 0, 0), (0.1, 0.1, 0.1))})
    assert edited.parts[0] is shape.parts[0] and edited.parts[2] is shape.parts[2]
    assert edited.parts[1] is not shape.parts[1]


@given(shapes())
def test_to_padded_and_from_arrays_round_trip(shape):
    z, g, valid = shape.to_padded(max_parts=len(shape) + 2)
    assert z.shape == (len(shape) + 2, DIM_Z) and g.shape == (len(shape) + 2, 15) and valid.dtype == bool
    assert not valid[-2:].any() and valid[: len(shape)].all()
    rebuilt = PartShape.from_arrays(z[: len(shape)], g[: len(shape)], valid[: len(shape)], labels=shape.labels)
    assert rebuilt.labels == shape.labels
    for a, b in zip(rebuilt.parts, shape.parts, strict=True):
        np.testing.assert_allclose(a.g.center, b.g.center, atol=1e-6)


def test_batch_shapes_pads_to_longest():
    chair = small_chair()
    z, g, valid = batch_shapes([chair, chair.compact().replace_parts({}), PartShape(parts=chair.parts[:2])])
    assert z.shape == (3, 4, DIM_Z) and g.shape == (3, 4, 15)
    assert valid.tolist()[2] == [True, True, False, False]


def test_compact_drops_invalid_parts():
    shape = small_chair()
    shape = shape.replace_parts({1: attrs.evolve(shape.parts[1], valid=False)})
    assert shape.n_valid == 3 and len(shape.compact()) == 3
    assert shape.compact().labels == ("seat", "leg", "leg")


def test_a_shape_holds_at_most_max_parts_and_copy_stops_there():
    from splice_core import Editor
    from splice_core.samples import geometric_chair
    from splice_core.shape import MAX_PARTS

    editor = Editor(geometric_chair(dim_z=4))
    with pytest.raises(InvalidValueError, match=f"more than the {MAX_PARTS}"):
        for _ in range(12):  # 6 parts doubling: 6 * 2**8 = 1536 > 1024
            editor.apply("copy", parts="*", offset=(0.01, 0, 0))
    assert len(editor.shape) <= MAX_PARTS and len(editor.shape) == 6 * 2 ** len(editor.history.entries)


def test_a_file_with_too_many_parts_is_refused_before_parts_are_built(tmp_path):
    import numpy as np

    from splice_core.errors import ShapeFileError
    from splice_core.file_format import load_shape, shape_to_record
    from splice_core.samples import geometric_chair
    from splice_core.shape import MAX_PARTS

    arrays, meta = shape_to_record(geometric_chair(dim_z=4), "")
    n = MAX_PARTS + 1
    arrays = {"z": np.zeros((n, 4), np.float32), "g": np.tile(arrays["g"][:1], (n, 1)), "valid": np.ones(n, bool)}
    meta = {**meta, "labels": [None] * n, "sources": [None] * n}
    from splice_core.file_format import write_container

    write_container(tmp_path / "big.shape.npz", {"format": "splice-shape", "shape": meta}, arrays)
    with pytest.raises(ShapeFileError, match=f"big.shape.npz.*{MAX_PARTS + 1} parts"):
        load_shape(tmp_path / "big.shape.npz")
