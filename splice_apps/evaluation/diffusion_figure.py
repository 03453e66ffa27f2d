"""The diffusion evaluation's picture: titled rows of rendered meshes.

:func:`diffusion_picture` draws 8 generated shapes, 4 completions (kept input | completed,
held parts grey-blue and added parts orange) and 4 refinements (before | after). Each
row is a list of *cells*; a cell is one or more meshes drawn side by side from one
shared camera (a before | after pair keeps its scale and framing), with a caption under
each frame. Rendering is the project's NumPy rasteriser (:mod:`splice_neural.render`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from PIL import Image, ImageDraw

from splice_apps.evaluation.decoded_shapes import ShapeDecoder
from splice_apps.evaluation.diffusion_setup import (
    DEFAULT_CONFIG,
    DEFAULT_REFINE_HOLD,
    DEFAULT_REFINE_PLAUSIBLE,
    Check,
    DiffusionEvalConfig,
    complete_chair,
    completion_chairs,
    fits,
    generate_group,
    generation_groups,
    refine_at,
)
from splice_core.shape import PartShape
from splice_neural.diffusion import DiffusionModel
from splice_neural.render import render_mesh, three_quarter_camera

#: RGBA of the parts a completion held, and of the parts it added.
KEPT_COLOR = (150, 162, 180, 255)
ADDED_COLOR = (242, 142, 43, 255)
BACKGROUND = (255, 255, 255)
TEXT_COLOR = (60, 60, 60)
#: Pixels: between frames of one cell, between cells, and the title band of a row.
FRAME_GAP, CELL_GAP, TITLE_HEIGHT, CAPTION_HEIGHT = 4, 16, 22, 16

#: One frame: a mesh and its caption.
Frame = tuple[Any, str]


def tint_completion(mesh: Any, face_part: np.ndarray | None, n_kept: int) -> Any:
    """A copy of ``mesh`` with faces of parts ``0 .. n_kept - 1`` (the held parts, which a
    completion lists first) in :data:`KEPT_COLOR` and all others in :data:`ADDED_COLOR`.

    Args:
        face_part: (F,) int64 part index per face, or None (then every face counts as kept).
    """
    tinted = mesh.copy()
    if len(tinted.faces) == 0:
        return tinted
    kept = np.ones(len(tinted.faces), bool) if face_part is None else np.asarray(face_part) < n_kept
    colors = np.empty((len(tinted.faces), 4), np.uint8)
    colors[kept] = KEPT_COLOR
    colors[~kept] = ADDED_COLOR
    tinted.visual.face_colors = colors
    return tinted


def render_cell(frames: Sequence[Frame], size: int) -> np.ndarray:
    """Frames side by side from one camera framing all their meshes, captions below.

    Returns:
        (size + CAPTION_HEIGHT, n * size + (n - 1) * FRAME_GAP, 3) uint8.
    """
    boxes = [mesh.bounds for mesh, _ in frames if len(mesh.faces)]
    camera = None
    if boxes:
        stacked = np.concatenate(boxes, axis=0)
        camera = three_quarter_camera(np.stack([stacked.min(axis=0), stacked.max(axis=0)]))
    width = len(frames) * size + (len(frames) - 1) * FRAME_GAP
    canvas = Image.new("RGB", (width, size + CAPTION_HEIGHT), BACKGROUND)
    draw = ImageDraw.Draw(canvas)
    for k, (mesh, caption) in enumerate(frames):
        x = k * (size + FRAME_GAP)
        image = render_mesh(mesh, size=(size, size), camera=camera, background=BACKGROUND, supersample=1)
        canvas.paste(Image.fromarray(image), (x, 0))
        draw.text((x + 4, size + 2), caption if len(mesh.faces) else f"{caption} (empty)", fill=TEXT_COLOR)
    return np.asarray(canvas)


def picture_grid(rows: Sequence[tuple[str, Sequence[Sequence[Frame]]]], size: int = 160) -> np.ndarray:
    """Stack titled rows of cells into one image (rows left-aligned, white padding).

    Args:
        rows: ``(title, cells)`` per row; each cell is a sequence of frames.
        size: pixel width and height of one frame.
    Returns:
        (H, W, 3) uint8 RGB.
    """
    strips = []
    for title, cells in rows:
        rendered = [render_cell(cell, size) for cell in cells if cell]
        width = sum(c.shape[1] for c in rendered) + CELL_GAP * max(0, len(rendered) - 1)
        strip = Image.new("RGB", (max(width, size), TITLE_HEIGHT + size + CAPTION_HEIGHT), BACKGROUND)
        ImageDraw.Draw(strip).text((4, 4), title, fill=TEXT_COLOR)
        x = 0
        for cell in rendered:
            strip.paste(Image.fromarray(cell), (x, TITLE_HEIGHT))
            x += cell.shape[1] + CELL_GAP
        strips.append(strip)
    if not strips:
        return np.full((size, size, 3), BACKGROUND, np.uint8)
    image = Image.new("RGB", (max(s.width for s in strips), sum(s.height for s in strips)), BACKGROUND)
    y = 0
    for strip in strips:
        image.paste(strip, (0, y))
        y += strip.height
    return np.asarray(image)


# --- the evaluation's picture ---------------------------------------------------------


def _round_robin(groups: Sequence[Sequence[Any]], count: int) -> list[Any]:
    """Up to ``count`` items taking one from each group in turn."""
    out: list[Any] = []
    for k in range(max((len(g) for g in groups), default=0)):
        out += [g[k] for g in groups if k < len(g)]
    return out[:count]


def diffusion_picture(
    model: DiffusionModel,
    decoder: ShapeDecoder,
    test_shapes: Sequence[PartShape],
    config: DiffusionEvalConfig = DEFAULT_CONFIG,
    generated: int = 8,
    completions: int = 4,
    refinements: int = 4,
    check: Check | None = None,
) -> np.ndarray:
    """Rows of generated shapes, completions (kept input | completed) and refinements
    (before | after at ``config.refine_ts[0]``), made with the same calls and seeds as the
    measurements, so a shared ``decoder`` decodes nothing twice; ``check`` is the
    generation's well-formedness check, as in the measurements.

    Returns:
        (H, W, 3) uint8 RGB.
    """
    categories = [s.metadata.get("category") for s in test_shapes]
    per_group = [
        [(shape, category or "") for shape in generate_group(model, config, category, check)]
        for category in generation_groups(model, (c for c in categories if c))
    ]
    gen_cells = [
        [(decoder(shape).mesh, f"{name} {shape.n_valid} parts".strip())]
        for shape, name in _round_robin(per_group, generated)
    ]
    chairs = completion_chairs(model, test_shapes)
    tries = [
        [(shape, keep, done) for done in complete_chair(model, shape, keep, config, k)]
        for k, (shape, keep) in enumerate(chairs)
    ]
    completion_cells = []
    for shape, keep, done in _round_robin(tries, completions):
        kept = PartShape(parts=[shape.parts[i] for i in keep], metadata=shape.metadata)
        before, after = decoder(kept), decoder(done)
        completion_cells.append(
            [
                (tint_completion(before.mesh, before.face_part, len(keep)), "kept"),
                (tint_completion(after.mesh, after.face_part, len(keep)), f"+{done.n_valid - len(keep)} parts"),
            ]
        )
    refine_cells = []
    fitting = [s for s in test_shapes if fits(model, s)]
    if config.refine_ts:
        t = config.refine_ts[0]
        for k, shape in enumerate(fitting[:refinements]):
            after = refine_at(model, shape, t, config.seed + k, DEFAULT_REFINE_HOLD, DEFAULT_REFINE_PLAUSIBLE)
            refine_cells.append([(decoder(shape).mesh, "input"), (decoder(after).mesh, f"refined t={t} (default)")])
    rows = [
        ("generated", gen_cells),
        ("completion: seat + back kept (grey-blue), added parts (orange)", completion_cells),
        ("refine of unedited shapes: before | after", refine_cells),
    ]
    return picture_grid([(title, cells) for title, cells in rows if cells], size=config.frame_size)
