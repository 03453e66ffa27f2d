"""Random box chairs as part sets: a stand-in training set for tests and benchmarks.

Each chair has a seat and a back, 2 or 4 legs, optionally 2 arms and 0–2 stretchers
(4–10 parts), with random proportions and a random back tilt. Poses are the exact
Gaussians of the boxes (σ = side / √12); codes ``z`` are a fixed per-label vector plus
noise scaled by the box size, so codes and poses are correlated the way encoded ones are.
"""

from __future__ import annotations

import numpy as np

from splice_core.gaussian import Gaussian
from splice_core.geometry import axis_angle_to_matrix
from splice_core.part import Part
from splice_core.shape import PartShape

LABELS = ("seat", "back", "leg", "arm", "stretcher")


def _box(center: np.ndarray, size: np.ndarray, rotation: np.ndarray | None = None) -> Gaussian:
    return Gaussian(
        center=center, radii=np.asarray(size) / np.sqrt(12.0), rotation=np.eye(3) if rotation is None else rotation
    )


def _chair_boxes(rng: np.random.Generator) -> list[tuple[str, Gaussian]]:
    width, depth = rng.uniform(0.35, 0.6), rng.uniform(0.35, 0.6)
    seat_y, thick = rng.uniform(-0.1, 0.05), rng.uniform(0.03, 0.08)
    leg_side = rng.uniform(0.03, 0.07)
    back_height = rng.uniform(0.25, 0.5)
    boxes = [("seat", _box(np.array([0.0, seat_y, 0.0]), np.array([width, thick, depth])))]
    tilt = axis_angle_to_matrix(np.array([1.0, 0.0, 0.0]), rng.uniform(-0.25, 0.05))
    back_center = np.array([0.0, seat_y + thick / 2 + back_height / 2, -depth / 2 + 0.03])
    boxes.append(("back", _box(back_center, np.array([width, back_height, 0.05]), tilt)))
    leg_length = seat_y + 0.45
    leg_y = seat_y - thick / 2 - leg_length / 2
    xs, zs = width / 2 - leg_side, depth / 2 - leg_side
    if rng.random() < 0.25:  # sled-like: two wide legs
        for x in (-xs, xs):
            boxes.append(("leg", _box(np.array([x, leg_y, 0.0]), np.array([leg_side, leg_length, depth * 0.9]))))
    else:
        for x in (-xs, xs):
            for z in (-zs, zs):
                boxes.append(("leg", _box(np.array([x, leg_y, z]), np.array([leg_side, leg_length, leg_side]))))
    if rng.random() < 0.5:
        arm_y = seat_y + rng.uniform(0.12, 0.2)
        for x in (-width / 2, width / 2):
            boxes.append(("arm", _box(np.array([x, arm_y, 0.0]), np.array([0.04, 0.04, depth * 0.9]))))
    for k in range(int(rng.integers(0, 3))):
        y = leg_y - leg_length * (0.1 + 0.3 * k)
        boxes.append(("stretcher", _box(np.array([0.0, y, 0.0]), np.array([width - 2 * leg_side, 0.03, 0.03]))))
    return boxes


def random_box_chairs(n: int, latent_dim: int = 128, seed: int = 0) -> list[PartShape]:
    """``n`` random chairs with 4–10 labelled parts each and codes of size ``latent_dim``."""
    rng = np.random.default_rng(seed)
    prototypes = {label: np.random.default_rng(index).standard_normal(latent_dim) for index, label in enumerate(LABELS)}
    shapes = []
    for index in range(n):
        parts = []
        for label, g in _chair_boxes(rng):
            code = prototypes[label] * (1.0 + 3.0 * g.radii.max()) + 0.3 * rng.standard_normal(latent_dim)
            parts.append(Part(z=code.astype(np.float32), g=g, label=label, source=f"synthetic:{index}"))
        shapes.append(PartShape(parts=parts, metadata={"name": f"box-chair-{index}", "category": "chair"}))
    return shapes
