"""Procedural lamps: table lamps, floor lamps (one or several heads) and desk lamps.

Design units are metres with the floor at y = 0 and the stem on the y axis; a desk
lamp's head reaches towards +z. Labels: ``base``, ``leg``, ``stem``, ``arm``,
``joint``, ``shade``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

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

_UP = np.array([0.0, 1.0, 0.0])
#: A desk lamp's shade axis (wide end pointing down and forward, +z).
_HEAD_AXIS = np.array([0.0, 0.8, -0.6])
#: How far below the wrist a desk lamp's shade reaches: this times the shade height
#: (to the rim's centre) plus _RIM_DROP times its radius (the rim's tilt).
_SHADE_DROP = 0.8 * 0.8
_RIM_DROP = 0.6


@dataclass(frozen=True)
class LampParams:
    """Everything that determines one lamp (lengths in metres, angles in radians)."""

    kind: str  # "table" | "floor" | "desk"
    base_style: str  # "disc" | "square" | "tripod"
    base_size: float  # disc radius, half side of a square base, or tripod leg reach
    base_thickness: float
    stem_height: float
    stem_radius: float
    stem_profile: str  # "straight" | "vase" | "tapered"
    shade_style: str  # "drum" | "cone" | "dome"
    shade_radius: float  # the open (wide) end
    shade_top_ratio: float  # closed end radius / open end radius
    shade_height: float
    n_heads: int  # floor lamps: shades on arms; 1 = a single shade on the stem
    arm_length: float
    arm_angle: float  # arm elevation above horizontal (negative droops)
    arm_radius: float
    lower_arm_angle: float  # desk lamp: lean of the lower arm from vertical, towards -z
    upper_arm_angle: float  # desk lamp: upper arm elevation, towards +z
    joint_radius: float


def sample_params(rng: np.random.Generator) -> LampParams:
    """Draw one lamp's parameters."""
    kind = choice(rng, ("table", "floor", "desk"), (0.4, 0.3, 0.3))
    if kind == "table":
        stem_height = uniform(rng, 0.25, 0.5)
        shade_radius = max(uniform(rng, 0.3, 0.55) * stem_height, 0.09)
    elif kind == "floor":
        stem_height, shade_radius = uniform(rng, 1.1, 1.6), uniform(rng, 0.15, 0.28)
    else:
        stem_height, shade_radius = uniform(rng, 0.25, 0.4), uniform(rng, 0.06, 0.11)
    n_heads = integer(rng, 2, 3) if kind == "floor" and chance(rng, 0.35) else 1
    arm_length = uniform(rng, 0.25, 0.45)
    extent = max(
        stem_height + 2 * shade_radius,
        2 * (arm_length + shade_radius) if n_heads > 1 else 2 * shade_radius,
        stem_height + arm_length + shade_radius if kind == "desk" else 0.3,
    )
    floor = MIN_THICKNESS * extent
    if kind == "floor":
        base_style = choice(rng, ("disc", "square", "tripod"), (0.5, 0.2, 0.3))
    else:
        base_style = choice(rng, ("disc", "square"), (0.7, 0.3))
    if base_style == "tripod":
        base_size = uniform(rng, 0.25, 0.4)
    else:
        base_size = uniform(rng, 0.07, 0.16) * (1.6 if kind == "floor" else 1.0)
    if n_heads > 1:
        shade_radius *= 0.6
    shade_style = choice(rng, ("drum", "cone", "dome"), (0.4, 0.4, 0.2))
    shade_height = shade_radius * uniform(rng, 0.8, 1.4)
    base_thickness = thickness(rng, 0.02, 0.05, floor)
    lower_arm_angle = math.radians(uniform(rng, 5.0, 40.0))
    upper_arm_angle = math.radians(uniform(rng, -20.0, 25.0))
    if kind == "desk":  # lift the head so the shade's rim clears the floor
        elbow_y = base_thickness + stem_height * math.cos(lower_arm_angle)
        lowest_wrist = 0.01 + _SHADE_DROP * shade_height + _RIM_DROP * shade_radius
        sine = (lowest_wrist - elbow_y) / arm_length
        upper_arm_angle = max(upper_arm_angle, math.asin(min(max(sine, -1.0), 1.0)))
    return LampParams(
        kind=kind,
        base_style=base_style,
        base_size=base_size,
        base_thickness=base_thickness,
        stem_height=stem_height,
        stem_radius=thickness(rng, 0.01, 0.03, floor / 2),
        stem_profile=choice(rng, ("straight", "vase", "tapered"), (0.5, 0.3, 0.2)) if kind == "table" else "straight",
        shade_style=shade_style,
        shade_radius=shade_radius,
        shade_top_ratio=uniform(rng, 0.5, 0.85) if shade_style == "drum" else uniform(rng, 0.1, 0.3),
        shade_height=shade_height,
        n_heads=n_heads,
        arm_length=arm_length,
        arm_angle=math.radians(uniform(rng, -15.0, 35.0)),
        arm_radius=thickness(rng, 0.008, 0.02, floor / 2),
        lower_arm_angle=lower_arm_angle,
        upper_arm_angle=upper_arm_angle,
        joint_radius=thickness(rng, 0.015, 0.03, floor / 2),
    )


def build(p: LampParams) -> list[MeshPart]:
    """Build the labelled parts of a lamp (design units, floor at y = 0)."""
    parts = _base(p)
    if p.kind == "desk":
        return parts + _desk_arms(p)
    y0 = 0.25 * p.stem_height - 0.04 if p.base_style == "tripod" else 0.5 * p.base_thickness
    top = np.array([0.0, p.stem_height, 0.0])
    parts.append(part("stem", _stem(p, y0)))
    if p.n_heads == 1:
        parts.append(part("shade", _shade(p, top - [0.0, 0.35 * p.shade_height, 0.0], _UP)))
        return parts
    for k in range(p.n_heads):
        a = math.pi / 2 + 2 * math.pi * k / p.n_heads
        d = np.array(
            [
                math.cos(a) * math.cos(p.arm_angle),
                math.sin(p.arm_angle),
                math.sin(a) * math.cos(p.arm_angle),
            ]
        )
        tip = top + d * p.arm_length
        parts.append(part("arm", m.cylinder(top - 0.02 * d, tip, p.arm_radius, 12)))
        closed_end = tip + [0.0, 0.3 * p.shade_height, 0.0]
        parts.append(part("shade", _shade(p, closed_end - [0.0, p.shade_height, 0.0], _UP)))
    return parts


def _base(p: LampParams) -> list[MeshPart]:
    t = p.base_thickness
    if p.base_style == "disc":
        r = p.base_size
        return [part("base", m.lathe([0.0, 0.0, 0.0], _UP, [0.0, 0.5 * t, t], [r, r, 0.75 * r], 24))]
    if p.base_style == "square":
        s = 2 * p.base_size
        return [part("base", m.box([0.0, t / 2, 0.0], [s, t, s]))]
    hub_y = 0.25 * p.stem_height
    parts = [
        part(
            "base",
            m.cylinder(
                [0.0, hub_y - 0.04, 0.0],
                [0.0, hub_y + 0.04, 0.0],
                max(2.0 * p.stem_radius, 0.03),
                16,
            ),
        )
    ]
    for k in range(3):
        a = -math.pi / 2 + 2 * math.pi * k / 3
        foot = np.array([math.cos(a) * p.base_size, t / 2, math.sin(a) * p.base_size])
        parts.append(part("leg", m.capsule([0.0, hub_y, 0.0], foot, t / 2, 12)))
    return parts


def _stem(p: LampParams, y0: float) -> m.Piece:
    r = p.stem_radius
    t = np.linspace(0.0, 1.0, 7)
    if p.stem_profile == "vase":
        radii = r * (1.0 + 2.5 * np.sin(np.pi * t) ** 2 * (1 - 0.5 * t))
    elif p.stem_profile == "tapered":
        radii = r * (1.6 - 0.6 * t)
    else:
        radii = np.full_like(t, r)
    return m.lathe([0.0, y0, 0.0], _UP, t * (p.stem_height - y0), radii, 16)


def _shade(p: LampParams, open_centre: np.ndarray, axis: np.ndarray) -> m.Piece:
    """A solid shade whose wide, open end is at ``open_centre`` (3,), narrowing along ``axis``."""
    r, h = p.shade_radius, p.shade_height
    if p.shade_style == "dome":
        s = np.linspace(0.0, 1.0, 6)[:-1]
        return m.lathe(open_centre, axis, s**1.2 * h, r * np.sqrt(1 - s**2) + 0.0, 24, end_apex=h)
    top = max(r * p.shade_top_ratio, MIN_THICKNESS)
    stations = [0.0, h] if p.shade_style == "drum" else [0.0, 0.6 * h, h]
    radii = [r, top] if p.shade_style == "drum" else [r, r * 0.55 + top * 0.45, top]
    return m.lathe(open_centre, axis, stations, radii, 24)


def _desk_arms(p: LampParams) -> list[MeshPart]:
    t = p.base_thickness
    elbow_len = p.stem_height
    lower = np.array([0.0, math.cos(p.lower_arm_angle), -math.sin(p.lower_arm_angle)])
    start = np.array([0.0, t, 0.0])
    elbow = start + lower * elbow_len
    upper = np.array([0.0, math.sin(p.upper_arm_angle), math.cos(p.upper_arm_angle)])
    wrist = elbow + upper * p.arm_length
    jr = p.joint_radius
    parts = [
        part("joint", m.sphere(start + [0.0, 0.3 * jr, 0.0], jr)),
        part("arm", m.cylinder(start, elbow, p.arm_radius, 12)),
        part("joint", m.sphere(elbow, jr)),
        part("arm", m.cylinder(elbow, wrist, p.arm_radius, 12)),
    ]
    # Head: the shade hangs from the wrist, opening downwards and forwards.
    open_centre = wrist - _HEAD_AXIS * (0.8 * p.shade_height)
    parts.append(part("shade", _shade(p, open_centre, _HEAD_AXIS)))
    return parts
