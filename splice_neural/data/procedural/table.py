"""Procedural tables: rectangular, round or oval tops on legs, a pedestal or trestles.

Design units are metres with the floor at y = 0 and the top centred on the y axis;
the long side of a rectangular top runs along x. Labels: ``top``, ``leg``,
``apron``, ``stretcher``, ``shelf``, ``column``, ``foot``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from splice_neural.data.procedural import _furniture as fu
from splice_neural.data.procedural import _mesh as m
from splice_neural.data.procedural._assembly import MeshPart, part
from splice_neural.data.procedural._sampling import (
    MIN_THICKNESS,
    chance,
    choice,
    integer,
    thickness,
    uniform,
)

#: (height range, width range) of each table kind, in metres.
_KINDS = {
    "coffee": ((0.35, 0.5), (0.6, 1.3)),
    "side": ((0.5, 0.7), (0.4, 0.65)),
    "dining": ((0.7, 0.78), (0.8, 1.8)),
    "bar": ((0.95, 1.08), (0.5, 0.85)),
}


@dataclass(frozen=True)
class TableParams:
    """Everything that determines one table (lengths in metres, angles in radians)."""

    height: float  # y of the top surface
    top_shape: str  # "rect" | "round" | "oval"
    top_width: float  # along x
    top_depth: float  # along z
    top_corner: float  # plan-view corner radius of a rect top
    top_thickness: float
    support: str  # "legs" | "pedestal" | "trestle"
    n_legs: int
    leg_section: str  # "square" | "round"
    leg_thickness: float
    leg_taper: float
    leg_splay: float
    leg_inset: float  # from the top's edge to a leg's centre
    apron_height: float  # 0 = no apron
    apron_thickness: float
    shelf_heights: tuple[float, ...]
    shelf_thickness: float
    stretcher_height: float  # 0 = no stretchers
    stretcher_thickness: float
    column_radius: float
    column_profile: str  # "straight" | "tapered" | "vase"
    foot_style: str  # "disc" | "cross"
    n_feet: int
    foot_size: float  # disc radius or foot bar length from the centre
    foot_thickness: float


def sample_params(rng: np.random.Generator) -> TableParams:
    """Draw one table's parameters."""
    kind = choice(rng, tuple(_KINDS), (0.25, 0.2, 0.4, 0.15))
    (h_lo, h_hi), (w_lo, w_hi) = _KINDS[kind]
    height = uniform(rng, h_lo, h_hi)
    top_shape = choice(rng, ("rect", "round", "oval"), (0.5, 0.3, 0.2))
    width = uniform(rng, w_lo, w_hi)
    if top_shape == "round":
        width = min(width, 1.3)
        depth = width
    elif top_shape == "oval":
        depth = width * uniform(rng, 0.5, 0.75)
    else:
        depth = min(width * uniform(rng, 0.45, 1.0), 1.0)
    floor = MIN_THICKNESS * max(width, depth, height)

    if top_shape == "round":
        support = choice(rng, ("legs", "pedestal"), (0.55, 0.45))
    elif width >= 0.9:
        support = choice(rng, ("legs", "pedestal", "trestle"), (0.75, 0.05, 0.2))
    else:
        support = choice(rng, ("legs", "pedestal"), (0.85, 0.15))

    n_legs = integer(rng, 3, 4) if top_shape == "round" else 4
    leg_thickness = thickness(rng, 0.035, max(0.035, min(0.08, 0.15 * min(width, depth))), floor)
    leg_splay = math.radians(uniform(rng, 2.0, 10.0)) if chance(rng, 0.3) else 0.0
    small = min(width, depth)
    top_corner = uniform(rng, 0.04, 0.2) * small if top_shape == "rect" and chance(rng, 0.4) else 0.0
    leg_inset = leg_thickness * 0.75 + max(uniform(rng, 0.0, 0.12) * small, 0.3 * top_corner)

    has_apron = support == "legs" and top_shape == "rect" and chance(rng, 0.5)
    n_shelves = choice(rng, (0, 1, 2), (0.65, 0.25, 0.1)) if support == "legs" else 0
    if n_shelves == 1:
        shelves: tuple[float, ...] = (height * uniform(rng, 0.15, 0.35),)
    elif n_shelves == 2:
        shelves = (height * uniform(rng, 0.12, 0.25), height * uniform(rng, 0.42, 0.55))
    else:
        shelves = ()
    has_stretchers = support == "trestle" or (support == "legs" and not shelves and chance(rng, 0.3))
    return TableParams(
        height=height,
        top_shape=top_shape,
        top_width=width,
        top_depth=depth,
        top_corner=top_corner,
        top_thickness=thickness(rng, 0.025, 0.06, floor),
        support=support,
        n_legs=n_legs,
        leg_section=choice(rng, ("square", "round")),
        leg_thickness=leg_thickness,
        leg_taper=max(uniform(rng, 0.55, 1.0), floor / leg_thickness) if chance(rng, 0.4) else 1.0,
        leg_splay=leg_splay,
        leg_inset=leg_inset,
        apron_height=uniform(rng, 0.05, 0.12) if has_apron else 0.0,
        apron_thickness=thickness(rng, 0.02, 0.03, floor),
        shelf_heights=shelves,
        shelf_thickness=thickness(rng, 0.02, 0.04, floor),
        stretcher_height=height * uniform(rng, 0.15, 0.4) if has_stretchers else 0.0,
        stretcher_thickness=max(leg_thickness * uniform(rng, 0.5, 0.8), floor),
        column_radius=thickness(rng, 0.035, 0.08, floor / 2.0),
        column_profile=choice(rng, ("straight", "tapered", "vase")),
        foot_style=choice(rng, ("disc", "cross")),
        n_feet=integer(rng, 3, 4),
        foot_size=max(width, depth) * uniform(rng, 0.3, 0.45),
        foot_thickness=thickness(rng, 0.025, 0.06, floor),
    )


def build(p: TableParams) -> list[MeshPart]:
    """Build the labelled parts of a table (design units, floor at y = 0)."""
    parts = [part("top", _top(p))]
    if p.support == "legs":
        parts += _legs(p)
    elif p.support == "pedestal":
        parts += _pedestal(p)
    else:
        parts += _trestle(p)
    return parts


def _outline(shape: str, width: float, depth: float, corner: float) -> np.ndarray:
    if shape == "rect":
        return m.rounded_rect_2d(width, depth, corner, 4)
    return m.circle_2d(width / 2.0, depth / 2.0, 32)


def _slab(outline: np.ndarray, y0: float, y1: float) -> m.Piece:
    return m.horizontal_loft(np.array([[0.0, y0, 0.0], [0.0, y1, 0.0]]), [outline, outline])


def _top(p: TableParams) -> m.Piece:
    outline = _outline(p.top_shape, p.top_width, p.top_depth, p.top_corner)
    return _slab(outline, p.height - p.top_thickness, p.height)


def _leg_axes(p: TableParams) -> list[tuple[np.ndarray, np.ndarray]]:
    ax, az = p.top_width / 2.0 - p.leg_inset, p.top_depth / 2.0 - p.leg_inset
    if p.top_shape == "rect":
        dirs = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
        tops = [(dx * ax, dz * az) for dx, dz in dirs]
    else:
        phase = math.pi / 2 if p.n_legs == 3 else math.pi / 4
        angles = phase + 2 * math.pi * np.arange(p.n_legs) / p.n_legs
        tops = [(ax * math.cos(a), az * math.sin(a)) for a in angles]
        dirs = [(math.cos(a), math.sin(a)) for a in angles]
    y_top = p.height - 0.5 * p.top_thickness
    return fu.splayed_legs(tops, dirs, y_top, p.leg_splay)


def _legs(p: TableParams) -> list[MeshPart]:
    axes = _leg_axes(p)
    parts = [part("leg", fu.leg(top, bottom, p.leg_section, p.leg_thickness, p.leg_taper)) for top, bottom in axes]
    ring = list(zip(axes, axes[1:] + axes[:1], strict=True))
    if p.apron_height > 0:
        y = p.height - p.top_thickness - p.apron_height / 2 + 0.005
        for a, b in ring:
            pa, pb = fu.point_at_height(*a, y), fu.point_at_height(*b, y)
            parts.append(part("apron", m.bar(pa, pb, p.apron_thickness, p.apron_height + 0.01)))
    if p.stretcher_height > 0:
        for a, b in ring:
            pa = fu.point_at_height(*a, p.stretcher_height)
            pb = fu.point_at_height(*b, p.stretcher_height)
            parts.append(part("stretcher", fu.rod(p.leg_section, pa, pb, p.stretcher_thickness)))
    for y in p.shelf_heights:
        corners = np.array([fu.point_at_height(*a, y) for a in axes])
        if p.top_shape == "rect":
            w, d = 2 * np.abs(corners[:, 0]).max(), 2 * np.abs(corners[:, 2]).max()
        else:  # the ellipse through the legs' axes
            r = np.hypot(corners[0, 0] / p.top_width, corners[0, 2] / p.top_depth)
            w, d = 2 * r * p.top_width, 2 * r * p.top_depth
        outline = _outline(p.top_shape, w, d, 0.0)
        parts.append(part("shelf", _slab(outline, y - p.shelf_thickness / 2, y + p.shelf_thickness / 2)))
    return parts


def _column(p: TableParams, y0: float, y1: float) -> m.Piece:
    r = p.column_radius
    t = np.linspace(0.0, 1.0, 6)
    if p.column_profile == "tapered":
        radii = r * (1.25 - 0.5 * t)
    elif p.column_profile == "vase":
        radii = r * (0.8 + 0.5 * np.sin(np.pi * t) ** 2)
    else:
        radii = np.full_like(t, r)
    return m.lathe([0.0, y0, 0.0], [0.0, 1.0, 0.0], t * (y1 - y0), radii, 20)


def _pedestal(p: TableParams) -> list[MeshPart]:
    t = p.foot_thickness
    column = _column(p, t * 0.5, p.height - 0.5 * p.top_thickness)
    parts = [part("column", column)]
    if p.foot_style == "disc":
        r = max(min(p.foot_size, 0.4 * min(p.top_width, p.top_depth)), 2.0 * p.column_radius)
        foot = m.lathe([0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.6 * t, t], [r, r, 0.8 * r], 32)
        parts.append(part("foot", foot))
    else:
        for k in range(p.n_feet):
            a = math.pi / 2 + 2 * math.pi * k / p.n_feet
            d = np.array([math.cos(a), 0.0, math.sin(a)])
            # no longer than 90% of the top's radius in that direction
            reach = 0.9 / math.hypot(2 * d[0] / p.top_width, 2 * d[2] / p.top_depth)
            tip = d * min(p.foot_size, reach) + [0.0, t / 2, 0.0]
            parts.append(part("foot", m.bar([0.0, t * 0.75, 0.0], tip, max(t, 0.8 * p.column_radius), t)))
    return parts


def _trestle(p: TableParams) -> list[MeshPart]:
    thick = p.leg_thickness
    board = max(0.25 * p.top_depth, 2 * thick)
    foot_h = p.foot_thickness
    y_top = p.height - 0.5 * p.top_thickness
    parts: list[MeshPart] = []
    xs = (-(p.top_width / 2 - p.leg_inset - 0.05), p.top_width / 2 - p.leg_inset - 0.05)
    for x in xs:
        parts.append(part("leg", m.box([x, (foot_h / 2 + y_top) / 2, 0.0], [thick, y_top - foot_h / 2, board])))
    for x in xs:
        length = 0.8 * p.top_depth
        parts.append(part("foot", m.box([x, foot_h / 2, 0.0], [1.5 * thick, foot_h, length])))
    y = p.stretcher_height
    parts.append(
        part(
            "stretcher",
            m.bar([xs[0], y, 0.0], [xs[1], y, 0.0], p.stretcher_thickness, 2 * p.stretcher_thickness),
        )
    )
    return parts
