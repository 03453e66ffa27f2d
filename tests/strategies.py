"""Hypothesis strategies and small builders shared by the core tests."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from splice_core.gaussian import Gaussian
from splice_core.geometry import quaternion_to_matrix
from splice_core.part import Part
from splice_core.shape import PartShape

LABELS = ("seat", "back", "leg", "arm")
DIM_Z = 4

finite = st.floats(min_value=-0.5, max_value=0.5, allow_nan=False, allow_infinity=False)
positive = st.floats(min_value=0.01, max_value=0.3, allow_nan=False)
vectors = st.tuples(finite, finite, finite)


@st.composite
def rotations(draw) -> np.ndarray:
    q = np.array(draw(st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 4)))
    if np.linalg.norm(q) < 1e-3:
        q = np.array([1.0, 0, 0, 0])
    return quaternion_to_matrix(q)


@st.composite
def gaussians(draw) -> Gaussian:
    return Gaussian(
        center=draw(vectors), radii=draw(st.tuples(positive, positive, positive)), rotation=draw(rotations())
    )


@st.composite
def parts(draw) -> Part:
    z = np.array(draw(st.lists(st.floats(-3, 3, allow_nan=False, width=32), min_size=DIM_Z, max_size=DIM_Z)))
    return Part(z=z, g=draw(gaussians()), label=draw(st.sampled_from(LABELS)))


@st.composite
def shapes(draw, min_parts: int = 1, max_parts: int = 6) -> PartShape:
    return PartShape(parts=draw(st.lists(parts(), min_size=min_parts, max_size=max_parts)), metadata={"name": "random"})


def box_part(center, size, label: str = "box", seed: int = 0) -> Part:
    z = np.random.default_rng(seed).standard_normal(DIM_Z).astype(np.float32)
    return Part(z=z, g=Gaussian(center=center, radii=np.asarray(size) / np.sqrt(12), rotation=np.eye(3)), label=label)


def small_chair() -> PartShape:
    return PartShape(
        parts=[
            box_part((0, 0, 0), (0.5, 0.06, 0.5), "seat", 0),
            box_part((0, 0.25, -0.22), (0.5, 0.45, 0.06), "back", 1),
            box_part((-0.2, -0.25, 0.2), (0.05, 0.4, 0.05), "leg", 2),
            box_part((0.2, -0.25, 0.2), (0.05, 0.4, 0.05), "leg", 3),
        ],
        metadata={"name": "small-chair", "category": "chair"},
    )


def assert_shapes_close(a: PartShape, b: PartShape, atol: float = 1e-9) -> None:
    assert len(a) == len(b)
    for pa, pb in zip(a.parts, b.parts, strict=True):
        assert pa.valid == pb.valid and pa.label == pb.label
        np.testing.assert_array_equal(pa.z, pb.z)
        np.testing.assert_allclose(pa.g.center, pb.g.center, atol=atol)
        np.testing.assert_allclose(pa.g.radii, pb.g.radii, atol=atol)
        np.testing.assert_allclose(pa.g.rotation, pb.g.rotation, atol=atol)
