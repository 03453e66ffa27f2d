"""Fixtures for the data-layer tests (helpers live in splice_data_testlib.py)."""

from __future__ import annotations

import pytest
from splice_data_testlib import boxes_mesh

from splice_neural.data.segmented_mesh import SegmentedMesh


@pytest.fixture
def table_mesh() -> SegmentedMesh:
    """A canonical-frame 'table': a top slab and two legs (closed boxes, 3 parts)."""
    return boxes_mesh(
        [
            ((-0.5, 0.1, -0.3), (0.5, 0.2, 0.3)),
            ((-0.45, -0.5, -0.05), (-0.35, 0.1, 0.05)),
            ((0.35, -0.5, -0.05), (0.45, 0.1, 0.05)),
        ],
        labels=["top", "leg", "leg"],
        category="table",
    )
