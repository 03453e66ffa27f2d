"""Checked orientation table for the PSB shapes of the real set.

PSB (SHREC'07 watertight) models come in arbitrary orientations. Each entry maps a PSB
id to the rotation into SPLICE's canonical frame (y up, front +z):

* ``axes``: the new x, y, z axes written as signed old axes, e.g. ``"z y -x"`` means
  ``x' = z, y' = y, z' = -x`` (a signed permutation with determinant +1);
* ``yaw``: optional extra rotation (degrees) about the new y axis, +z turning towards +x,
  for models not aligned to the axes;
* ``tilt``: optional extra rotation (degrees) about the new x axis, applied before yaw
  (only table 154, whose top is tilted by 15 degrees).

Conventions: chairs face +z (backrest at -z); tables stand on their legs with the long
side of the top along x (round tops keep their yaw); airplanes point their nose to +z
with the tail fin up (+y) and wings along x.

The table was set by rendering front/side/top views of the raw shapes and looking at
them; yaw/tilt values come from the minimum-area bounding rectangle of the top view
(tilt: the normal of the table top) and were checked the same way. The result is
``docs/data/real_shapes.png`` (``python -m splice_neural.data.real_sheet``).
"""

from __future__ import annotations

import numpy as np

from splice_core.errors import InvalidValueError

#: PSB id -> (axes, yaw_deg, tilt_deg)
PSB_ORIENTATION: dict[int, tuple[str, float, float]] = {
    # airplanes 61-80: most are z-up with the nose at -x
    61: ("-y z -x", 0.0, 0.0),
    62: ("x y z", 0.0, 0.0),
    63: ("x y z", 0.0, 0.0),
    64: ("-x z y", 0.0, 0.0),
    65: ("-y z -x", 0.0, 0.0),
    66: ("-y z -x", 0.0, 0.0),
    67: ("-y z -x", 0.0, 0.0),
    68: ("-y z -x", 0.0, 0.0),
    69: ("-y z -x", 0.0, 0.0),
    70: ("-y z -x", 0.0, 0.0),
    71: ("-y z -x", 0.0, 0.0),
    72: ("-y z -x", 0.0, 0.0),
    73: ("-y z -x", 0.0, 0.0),
    74: ("-y z -x", 0.0, 0.0),
    75: ("-y z -x", 0.0, 0.0),
    76: ("-y z -x", 0.0, 0.0),
    77: ("-x y -z", 0.0, 0.0),
    78: ("-y z -x", 0.0, 0.0),
    79: ("-y z -x", 0.0, 0.0),
    80: ("-y z -x", 0.0, 0.0),
    # chairs 101-120
    101: ("z y -x", 0.0, 0.0),
    102: ("-x y -z", -28.0, 0.0),
    103: ("z y -x", 0.0, 0.0),
    104: ("x z -y", 0.0, 0.0),
    105: ("x z -y", 0.0, 0.0),
    106: ("-y z -x", 0.0, 0.0),
    107: ("x y z", 41.0, 0.0),
    108: ("x y z", 136.0, 0.0),
    109: ("x y z", 0.0, 0.0),
    110: ("-x y -z", 0.0, 0.0),
    111: ("-x y -z", 0.0, 0.0),
    112: ("-x y -z", 0.0, 0.0),
    113: ("z y -x", 0.0, 0.0),
    114: ("x y z", 0.0, 0.0),
    115: ("z y -x", 0.0, 0.0),
    116: ("x y z", 0.0, 0.0),
    117: ("x y z", 0.0, 0.0),
    118: ("-z y x", 0.0, 0.0),
    119: ("x y z", 0.0, 0.0),
    120: ("x y z", 0.0, 0.0),
    # tables 141-160
    141: ("x -z y", 0.0, 0.0),
    142: ("x y z", 0.0, 0.0),
    143: ("x y z", 0.0, 0.0),
    144: ("x y z", 0.0, 0.0),
    145: ("x y z", 0.0, 0.0),
    146: ("x y z", 0.0, 0.0),
    147: ("x y z", 0.0, 0.0),
    148: ("x y z", 0.0, 0.0),
    149: ("x y z", 0.0, 0.0),
    150: ("x y z", 0.0, 0.0),
    151: ("x y z", 0.0, 0.0),
    152: ("z y -x", 0.0, 0.0),
    153: ("y z x", 0.0, 0.0),
    154: ("x z -y", 9.0, -15.15),
    155: ("x y z", 0.0, 0.0),
    156: ("x y z", 33.0, 0.0),
    157: ("x y z", 0.0, 0.0),
    158: ("x y z", -56.0, 0.0),
    159: ("y z x", 0.0, 0.0),
    160: ("y x -z", 0.0, 0.0),
}


def axes_matrix(axes: str) -> np.ndarray:
    """(3, 3) float64 signed permutation for an ``axes`` string such as ``"z y -x"``."""
    tokens = axes.split()
    if len(tokens) != 3:
        raise InvalidValueError(f"axes must name 3 signed axes, got {axes!r}")
    matrix = np.zeros((3, 3))
    for row, token in enumerate(tokens):
        axis = token.lstrip("+-")
        if axis not in ("x", "y", "z"):
            raise InvalidValueError(f"bad axis {token!r} in {axes!r}")
        matrix[row, "xyz".index(axis)] = -1.0 if token.startswith("-") else 1.0
    if abs(np.linalg.det(matrix) - 1.0) > 1e-9:
        raise InvalidValueError(f"axes {axes!r} are not a proper rotation (det != +1)")
    return matrix


def rotation_y(degrees: float) -> np.ndarray:
    """(3, 3) rotation about +y by ``degrees`` (+z turns towards +x)."""
    t = np.radians(degrees)
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rotation_x(degrees: float) -> np.ndarray:
    """(3, 3) rotation about +x by ``degrees`` (+y turns towards +z)."""
    t = np.radians(degrees)
    c, s = np.cos(t), np.sin(t)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def psb_rotation(psb_id: int) -> np.ndarray:
    """(3, 3) float64 rotation taking PSB model ``psb_id`` into the canonical frame.

    Raises:
        KeyError: ``psb_id`` is not one of the real set's PSB models.
    """
    axes, yaw, tilt = PSB_ORIENTATION[int(psb_id)]
    return rotation_y(yaw) @ rotation_x(tilt) @ axes_matrix(axes)
