"""Procedural chairs: seat, solid or slatted back, legs or a swivel base, optional arms.

Design units are metres with the floor at y = 0, the seat centred on the y axis, the
sitter facing +z and the back at -z. Labels: ``seat``, ``back``, ``back_post``,
``back_rail``, ``back_slat``, ``leg``, ``stretcher``, ``column``, ``spoke``,
``wheel``, ``arm``.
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


@dataclass(frozen=True)
class ChairParams:
    """Everything that determines one chair (lengths in metres, angles in radians)."""

    seat_width: float  # along x
    seat_depth: float  # along z
    seat_thickness: float
    seat_height: float  # y of the seat's top surface
    seat_corner: float  # plan-view corner radius; 0 = sharp box
    back_style: str  # "solid" | "vertical_slats" | "horizontal_slats"
    back_height: float  # above the seat top, before tilt
    back_width: float
    back_thickness: float
    back_tilt: float  # top leans towards -z
    back_top_scale: float  # solid back: top width / bottom width
    n_slats: int
    slat_size: float  # width of vertical slats, height of horizontal ones
    post_width: float
    rail_height: float
    base_style: str  # "legs" | "swivel"
    n_legs: int
    leg_section: str  # "square" | "round"
    leg_thickness: float
    leg_taper: float  # bottom section size / top section size
    leg_splay: float  # outward lean of each leg
    leg_inset: float  # gap between a leg's outer face and the seat edge
    stretchers: str  # "none" | "sides" | "h" | "box"
    stretcher_height: float
    stretcher_thickness: float
    arms: str  # "none" | "bar" | "panel"
    arm_height: float  # top of the arm above the seat top
    arm_width: float
    arm_thickness: float
    column_radius: float
    spoke_length: float
    spoke_size: float
    wheel_radius: float
    wheel_width: float


def sample_params(rng: np.random.Generator) -> ChairParams:
    """Draw one chair's parameters."""
    seat_height = uniform(rng, 0.38, 0.52)
    seat_width = uniform(rng, 0.38, 0.6)
    seat_depth = seat_width * uniform(rng, 0.8, 1.15)
    back_height = uniform(rng, 0.25, 0.6)
    back_tilt = math.radians(uniform(rng, 0.0, 20.0))
    base_style = choice(rng, ("legs", "swivel"), (0.75, 0.25))
    leg_splay = math.radians(uniform(rng, 0.0, 12.0)) if chance(rng, 0.45) else 0.0
    spoke_length = uniform(rng, 0.26, 0.34)
    splay_reach = 2.0 * seat_height * math.tan(leg_splay)
    extent = max(
        seat_height + back_height,
        seat_width + splay_reach,
        seat_depth + splay_reach + back_height * math.sin(back_tilt),
        2.0 * spoke_length + 0.08 if base_style == "swivel" else 0.0,
    )
    floor = MIN_THICKNESS * extent

    seat_thickness = thickness(rng, 0.03, 0.08, floor)
    seat_corner = uniform(rng, 0.02, 0.15) * min(seat_width, seat_depth) if chance(rng, 0.5) else 0.0

    back_style = choice(rng, ("solid", "vertical_slats", "horizontal_slats"), (0.45, 0.3, 0.25))
    back_width = seat_width * uniform(rng, 0.8, 1.0)
    back_thickness = thickness(rng, 0.025, 0.05, floor / 0.8)  # slats are 0.8x as thick
    post_width = thickness(rng, 0.03, 0.05, floor)
    rail_height = thickness(rng, 0.04, 0.09, floor)
    n_slats = integer(rng, 2, 6)
    slat_size = thickness(rng, 0.03, 0.07, floor)
    # Space the slats share: between the posts, or the slatted height of the back.
    room = back_width - 2.0 * post_width if back_style == "vertical_slats" else 0.6 * back_height
    if base_style == "swivel":
        n_slats = min(n_slats, 3)  # a swivel base has 11 parts; keep chairs <= 20 parts
    while n_slats > 2 and n_slats * slat_size > 0.7 * room:
        n_slats -= 1
    slat_size = max(min(slat_size, 0.7 * room / n_slats), floor)

    n_legs = choice(rng, (3, 4, 5), (0.15, 0.7, 0.15))
    leg_section = choice(rng, ("square", "round"))
    leg_thickness = thickness(rng, 0.03, 0.06, floor)
    leg_taper = max(uniform(rng, 0.6, 1.0), floor / leg_thickness) if chance(rng, 0.4) else 1.0
    leg_inset = max(uniform(rng, 0.0, 0.04), 0.3 * seat_corner)
    stretchers = choice(rng, ("none", "sides", "h", "box"), (0.5, 0.15, 0.2, 0.15))
    if n_legs != 4 or base_style != "legs":
        stretchers = "none"

    return ChairParams(
        seat_width=seat_width,
        seat_depth=seat_depth,
        seat_thickness=seat_thickness,
        seat_height=seat_height,
        seat_corner=seat_corner,
        back_style=back_style,
        back_height=back_height,
        back_width=back_width,
        back_thickness=back_thickness,
        back_tilt=back_tilt,
        back_top_scale=uniform(rng, 0.85, 1.1),
        n_slats=n_slats,
        slat_size=slat_size,
        post_width=post_width,
        rail_height=rail_height,
        base_style=base_style,
        n_legs=n_legs,
        leg_section=leg_section,
        leg_thickness=leg_thickness,
        leg_taper=leg_taper,
        leg_splay=leg_splay,
        leg_inset=leg_inset,
        stretchers=stretchers,
        stretcher_height=seat_height * uniform(rng, 0.15, 0.4),
        stretcher_thickness=max(leg_thickness * uniform(rng, 0.5, 0.8), floor),
        arms=choice(rng, ("none", "bar", "panel"), (0.65, 0.25, 0.1)),
        arm_height=min(uniform(rng, 0.16, 0.26), 0.7 * back_height * math.cos(back_tilt)),
        arm_width=thickness(rng, 0.04, 0.08, floor / 0.7),  # posts are 0.7x as wide
        arm_thickness=thickness(rng, 0.025, 0.045, floor),
        column_radius=thickness(rng, 0.022, 0.04, floor / 2.0),
        spoke_length=spoke_length,
        spoke_size=thickness(rng, 0.03, 0.045, floor),
        wheel_radius=thickness(rng, 0.025, 0.04, floor / 2.0),
        wheel_width=thickness(rng, 0.022, 0.035, floor),
    )


def build(p: ChairParams) -> list[MeshPart]:
    """Build the labelled parts of a chair (design units, floor at y = 0)."""
    parts = [part("seat", _seat(p))]
    parts += _back(p)
    parts += _legs(p) if p.base_style == "legs" else _swivel_base(p)
    parts += _arms(p)
    return parts


def _seat(p: ChairParams) -> m.Piece:
    outline = m.rounded_rect_2d(p.seat_width, p.seat_depth, p.seat_corner, 4)
    y0, y1 = p.seat_height - p.seat_thickness, p.seat_height
    return m.horizontal_loft(np.array([[0.0, y0, 0.0], [0.0, y1, 0.0]]), [outline, outline])


def _back_pivot(p: ChairParams) -> np.ndarray:
    """(3,) point on the seat's top surface about which the back tilts."""
    return np.array([0.0, p.seat_height, -p.seat_depth / 2.0 + p.back_thickness / 2.0])


def _upright(x: float, width: float, depth: float, y0: float, y1: float) -> m.Piece:
    return m.box([x, (y0 + y1) / 2.0, 0.0], [width, y1 - y0, depth])


def _back(p: ChairParams) -> list[MeshPart]:
    """Back parts, built upright in a local frame then tilted about the pivot."""
    y0 = -0.5 * p.seat_thickness  # sunk into the seat so the back never floats
    top, t = p.back_height, p.back_thickness
    half = p.back_width / 2.0
    local: list[MeshPart] = []
    if p.back_style == "solid":
        bottom = m.rounded_rect_2d(p.back_width, t, 0.0)
        upper = m.rounded_rect_2d(p.back_width * p.back_top_scale, t, 0.0)
        centres = np.array([[0.0, y0, 0.0], [0.0, top, 0.0]])
        local.append(part("back", m.horizontal_loft(centres, [bottom, upper])))
    else:
        pw = p.post_width
        for sign in (-1.0, 1.0):
            local.append(part("back_post", _upright(sign * (half - pw / 2), pw, t, y0, top)))
        slat_t = 0.8 * t
        inner = half - pw / 2.0  # slats and rails reach halfway into the posts
        if p.back_style == "vertical_slats":
            local.append(
                part(
                    "back_rail",
                    m.box([0.0, top - p.rail_height / 2, 0.0], [2 * inner, p.rail_height, slat_t]),
                )
            )
            gap_lo, gap_hi = -half + pw, half - pw
            slat_top = top - p.rail_height / 2.0
            for k in range(p.n_slats):
                x = gap_lo + (k + 1) * (gap_hi - gap_lo) / (p.n_slats + 1)
                local.append(part("back_slat", _upright(x, p.slat_size, slat_t, y0, slat_top)))
        else:
            h = p.slat_size
            lowest = 0.35 * top + h / 2.0
            for k in range(p.n_slats):
                y = top - h / 2.0 - k * (top - h / 2.0 - lowest) / max(p.n_slats - 1, 1)
                local.append(part("back_slat", m.box([0.0, y, 0.0], [2 * inner, h, slat_t])))
    rotation = m.rotation_x(-p.back_tilt)
    pivot = _back_pivot(p)
    return [MeshPart(q.label, tuple(m.transform(pc, rotation, pivot) for pc in q.pieces)) for q in local]


def _leg_axes(p: ChairParams) -> list[tuple[np.ndarray, np.ndarray]]:
    """(top, bottom) centre points, each (3,), of every leg."""
    inset = p.leg_thickness / 2.0 + p.leg_inset
    ax, az = p.seat_width / 2.0 - inset, p.seat_depth / 2.0 - inset
    if p.n_legs == 4:
        dirs = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]  # BL, BR, FR, FL
    else:
        angles = -math.pi / 2 + 2 * math.pi * np.arange(p.n_legs) / p.n_legs
        dirs = [(math.cos(a), math.sin(a)) for a in angles]
    tops = [(dx * ax, dz * az) for dx, dz in dirs]
    return fu.splayed_legs(tops, dirs, p.seat_height - 0.5 * p.seat_thickness, p.leg_splay)


def _legs(p: ChairParams) -> list[MeshPart]:
    axes = _leg_axes(p)
    parts = [part("leg", fu.leg(top, bottom, p.leg_section, p.leg_thickness, p.leg_taper)) for top, bottom in axes]

    def at(leg: int, y: float) -> np.ndarray:
        return fu.point_at_height(*axes[leg], y)

    y, t = p.stretcher_height, p.stretcher_thickness
    links: list[tuple[np.ndarray, np.ndarray]] = []
    if p.stretchers in ("sides", "h", "box"):
        links += [(at(0, y), at(3, y)), (at(1, y), at(2, y))]
    if p.stretchers == "h":
        links.append(((links[0][0] + links[0][1]) / 2, (links[1][0] + links[1][1]) / 2))
    if p.stretchers == "box":
        y2 = y + 1.2 * t
        links += [(at(3, y2), at(2, y2)), (at(0, y2), at(1, y2))]
    parts += [part("stretcher", fu.rod(p.leg_section, a, b, t)) for a, b in links]
    return parts


def _swivel_base(p: ChairParams) -> list[MeshPart]:
    rw, s = p.wheel_radius, p.spoke_size
    tip_y = 1.75 * rw + s / 2.0
    hub_y = tip_y + 0.02
    column = m.cylinder(
        [0.0, hub_y - s / 2, 0.0],
        [0.0, p.seat_height - 0.5 * p.seat_thickness, 0.0],
        p.column_radius,
    )
    parts = [part("column", column)]
    angles = math.pi / 2 + 2 * math.pi * np.arange(5) / 5
    for a in angles:
        d = np.array([math.cos(a), 0.0, math.sin(a)])
        tip = d * p.spoke_length + [0.0, tip_y, 0.0]
        parts.append(part("spoke", m.bar([0.0, hub_y, 0.0], tip + d * s / 2, s, s)))
    for a in angles:
        d = np.array([math.cos(a), 0.0, math.sin(a)])
        across = np.array([-d[2], 0.0, d[0]]) * p.wheel_width / 2
        centre = d * p.spoke_length + [0.0, rw, 0.0]
        parts.append(part("wheel", m.cylinder(centre - across, centre + across, rw)))
    return parts


def _arms(p: ChairParams) -> list[MeshPart]:
    if p.arms == "none":
        return []
    y_top = p.seat_height + p.arm_height
    y_seat = p.seat_height - 0.5 * p.seat_thickness
    pivot = _back_pivot(p)
    # The back's centre plane at arm height, so the rest reaches into the back.
    z_rear = pivot[2] - p.arm_height * math.tan(p.back_tilt)
    z_front = p.seat_depth / 2.0 - 0.02
    w, t = p.arm_width, p.arm_thickness
    parts = []
    for sign in (-1.0, 1.0):
        x = sign * (p.seat_width / 2.0 - w / 2.0)
        if p.arms == "panel":
            panel = m.box(
                [x, (y_seat + y_top) / 2, (z_rear + z_front) / 2],
                [w, y_top - y_seat, z_front - z_rear],
            )
            parts.append(part("arm", panel))
            continue
        rest = m.box([x, y_top - t / 2, (z_rear + z_front) / 2], [w, t, z_front - z_rear])
        post = 0.7 * w
        z_posts = (z_front - post / 2, -p.seat_depth / 2 + p.back_thickness + post / 2 + 0.01)
        post_top = y_top - t / 3  # into the rest, so the pieces overlap rather than touch
        posts = [m.box([x, (y_seat + post_top) / 2, z], [post, post_top - y_seat, post]) for z in z_posts]
        parts.append(part("arm", rest, *posts))
    return parts
