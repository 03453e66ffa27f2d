"""The fixed colours parts are drawn in: same part index, same colour, everywhere."""

from __future__ import annotations

import numpy as np

#: (12, 4) uint8 RGBA, part ``i`` gets row ``i % 12``. Muted, distinguishable hues
#: (after Tableau 10, plus two), ordered so neighbouring indices contrast.
PART_PALETTE: np.ndarray = np.array(
    [
        (78, 121, 167, 255),  # blue
        (242, 142, 43, 255),  # orange
        (89, 161, 79, 255),  # green
        (225, 87, 89, 255),  # red
        (176, 122, 161, 255),  # purple
        (237, 201, 72, 255),  # yellow
        (118, 183, 178, 255),  # teal
        (255, 157, 167, 255),  # pink
        (156, 117, 95, 255),  # brown
        (140, 140, 200, 255),  # lavender
        (160, 200, 110, 255),  # lime
        (186, 176, 172, 255),  # warm grey
    ],
    dtype=np.uint8,
)
PART_PALETTE.setflags(write=False)

#: RGBA of faces that carry no part information.
NEUTRAL_COLOR: np.ndarray = np.array((190, 190, 196, 255), dtype=np.uint8)
NEUTRAL_COLOR.setflags(write=False)


def part_colors(part_ids: np.ndarray) -> np.ndarray:
    """Colours for part indices.

    Args:
        part_ids: (K,) integer part indices; negative means "no part".
    Returns:
        (K, 4) uint8 RGBA (a new, writable array).
    """
    ids = np.asarray(part_ids, dtype=np.int64).reshape(-1)
    out = PART_PALETTE[np.mod(ids, len(PART_PALETTE))].copy()
    out[ids < 0] = NEUTRAL_COLOR
    return out
