"""A vertical colour bar beside a picture: the heat scale of an attention view, labelled."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from PIL import Image, ImageDraw

from splice_neural.meshing.heat_scale import heat_colors

#: Width (pixels) of the strip the bar and its labels take on the right.
BAR_STRIP = 96


def with_colour_bar(
    image: np.ndarray,
    title: str,
    *,
    ticks: Sequence[float] = (0.0, 0.5, 1.0),
    background: Sequence[int] = (255, 255, 255),
) -> np.ndarray:
    """``image`` with a strip on its right: the heat scale from 0 (bottom) to 1 (top).

    Args:
        image: (H, W, 3) uint8 RGB.
        title: drawn above the bar (e.g. ``"attention: back"``), wrapped at spaces.
        ticks: weights labelled beside the bar.
        background: RGB of the strip.
    Returns:
        (H, W + BAR_STRIP, 3) uint8 RGB.
    """
    height = image.shape[0]
    strip = np.empty((height, BAR_STRIP, 3), dtype=np.uint8)
    strip[:] = np.asarray(background, dtype=np.uint8)[:3]
    top, bottom = max(34, height // 8), height - max(16, height // 12)
    rows = np.arange(top, bottom)
    weights = 1.0 - (rows - top) / max(1, bottom - top - 1)  # 1 at the top
    strip[top:bottom, 10:30] = heat_colors(weights)[:, None, :3]
    canvas = Image.fromarray(np.concatenate([image, strip], axis=1))
    draw = ImageDraw.Draw(canvas)
    left = image.shape[1]
    draw.rectangle((left + 9, top - 1, left + 30, bottom), outline=(90, 90, 90))
    for tick in ticks:
        y = int(round(top + (1.0 - tick) * (bottom - top - 1)))
        draw.line((left + 30, y, left + 35, y), fill=(90, 90, 90))
        draw.text((left + 38, y - 6), f"{tick:g}", fill=(60, 60, 60))
    for k, line in enumerate(_wrap(title, 14)[:3]):
        draw.text((left + 6, 4 + 11 * k), line, fill=(60, 60, 60))
    return np.asarray(canvas)


def _wrap(text: str, width: int) -> list[str]:
    lines: list[str] = []
    for word in text.split():
        if lines and len(lines[-1]) + 1 + len(word) <= width:
            lines[-1] += " " + word
        else:
            lines.append(word)
    return lines or [""]
