"""Shapes and edits shared by the incremental-update tests.

``partnet_3223`` is the Gaussians (centre, standard deviations, rotation as a
quaternion w, x, y, z) that the shipped checkpoint's encoder predicts for real test
chair partnet_3223, rounded: its poses only, no geometry, with seeded codes, so a
tiny network can decode it in a test (labels shortened from PartNet's ``*_frame_*``).
"""

from __future__ import annotations

import numpy as np

from splice_core.editor import Editor
from splice_core.gaussian import Gaussian
from splice_core.geometry import quaternion_to_matrix
from splice_core.part import Part
from splice_core.plugins import PluginRegistry
from splice_core.shape import PartShape

PARTNET_3223 = (
    ("back_single_surface", (-0.0016, 0.0617, -0.2538), (0.1427, 0.1188, 0.0717), (0.9931, -0.0944, 0.023, 0.0651)),
    ("back_vertical_bar", (0.2568, 0.1046, -0.3588), (0.0208, 0.0985, 0.0489), (0.9926, -0.1211, 0.0035, -0.0023)),
    ("back_vertical_bar", (-0.2586, 0.1062, -0.3575), (0.0213, 0.1063, 0.0514), (0.9916, -0.1291, 0.0047, -0.003)),
    ("back_horizontal_bar", (0.0086, 0.4331, -0.4053), (0.1344, 0.051, 0.0252), (0.9999, -0.0102, -0.0087, 0.005)),
    ("seat_single_surface", (-0.0016, -0.1057, 0.1945), (0.1532, 0.0472, 0.1503), (0.9921, -0.0023, 0.1255, 0.0031)),
    ("seat_frame_bar", (-0.2574, -0.1009, 0.0333), (0.0231, 0.0269, 0.1348), (1.0, -0.0, 0.0002, -0.0047)),
    ("seat_frame_bar", (0.257, -0.0988, 0.0393), (0.0239, 0.0304, 0.1442), (1.0, -0.0019, 0.0003, -0.0045)),
    ("leg", (-0.2584, -0.3152, 0.3773), (0.024, 0.1196, 0.037), (0.9974, -0.0722, 0.0026, -0.0005)),
    ("leg", (0.257, -0.3266, 0.3793), (0.0228, 0.1071, 0.0372), (0.9974, -0.0715, 0.0008, -0.0)),
    ("leg", (0.2635, -0.2628, 0.0339), (0.0264, 0.0858, 0.1153), (0.9991, -0.0419, -0.0009, 0.0017)),
    ("leg", (-0.2514, -0.2637, 0.0319), (0.0263, 0.0874, 0.1147), (0.9991, -0.0429, -0.0009, 0.0017)),
)

#: The edits of ``benchmarks/meshing.py``.
EDITS = {
    "move": {"offset": (0.06, 0.0, 0.04)},
    "rotate": {"axis": (0, 1, 0), "degrees": 20.0},
    "scale": {"factors": 1.2},
}


def partnet_3223(dim_z: int, seed: int = 0) -> PartShape:
    """The poses of real chair partnet_3223 with seeded codes of size ``dim_z``."""
    rng = np.random.default_rng(seed)
    parts = [
        Part(
            z=rng.standard_normal(dim_z).astype(np.float32),
            g=Gaussian(center=center, radii=radii, rotation=quaternion_to_matrix(np.array(q))),
            label=label,
        )
        for label, center, radii, q in PARTNET_3223
    ]
    return PartShape(parts=parts, metadata={"name": "partnet_3223-poses"})


def smallest_and_largest(shape: PartShape) -> dict[str, int]:
    """Indices of the valid parts with the smallest and the largest Gaussian volume."""
    volumes = [float(np.prod(p.g.radii)) if p.valid else np.nan for p in shape.parts]
    return {"smallest": int(np.nanargmin(volumes)), "largest": int(np.nanargmax(volumes))}


def edited(shape: PartShape, op: str, index: int, **params) -> PartShape:
    """``shape`` after built-in op ``op`` on part ``index`` (default parameters: :data:`EDITS`)."""
    editor = Editor(shape, registry=PluginRegistry(autoload=False))
    editor.apply(op, parts=index, **(params or EDITS.get(op, {})))
    return editor.shape
