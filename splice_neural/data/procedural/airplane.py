"""Procedural airplanes: airliners, fighters and light aircraft.

Design units: fuselage length 1 along z from -0.5 (tail) to +0.5 (nose), y up, wing
span along x. Labels: ``fuselage``, ``wing``, ``horizontal_stabilizer``,
``tail_fin``, ``engine``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from splice_neural.data.procedural import _mesh as m
from splice_neural.data.procedural._assembly import MeshPart, part
from splice_neural.data.procedural._sampling import MIN_THICKNESS, chance, choice, uniform

#: Chord stations of the wing section, leading edge (0) to trailing edge (1).
_CHORD = np.array([0.0, 0.03, 0.12, 0.3, 0.5, 0.75, 1.0])
#: Symmetric NACA 4-digit half-thickness per unit thickness ratio (open trailing edge).
_HALF = 5 * (0.2969 * np.sqrt(_CHORD) - 0.126 * _CHORD - 0.3516 * _CHORD**2 + 0.2843 * _CHORD**3 - 0.1015 * _CHORD**4)


@dataclass(frozen=True)
class Surface:
    """A tapered, swept lifting surface (wing, stabilizer or fin) on one side.

    The root section lies in a plane through ``root`` (leading-edge point, (3,)); the
    surface extends ``span`` along ``direction`` (unit (3,) pointing outward, e.g. +x
    for a right wing or +y for a fin), its leading edge swept back (-z) by ``sweep``.
    """

    root: tuple[float, float, float]
    direction: tuple[float, float, float]
    span: float
    root_chord: float
    taper: float  # tip chord / root chord
    sweep: float  # leading-edge sweep, radians
    thickness_ratio: float  # max thickness / chord
    min_thickness: float  # absolute floor on the max thickness


@dataclass(frozen=True)
class AirplaneParams:
    """Everything that determines one airplane (fuselage length 1, angles in radians)."""

    style: str  # "airliner" | "fighter" | "light"
    radius: float  # fuselage radius
    squash: float  # fuselage height / width
    nose_length: float
    nose_shape: str  # "round" | "pointed"
    tail_length: float
    tail_rise: float  # upward offset of the tail tip's centre
    wing: Surface  # right wing; the left one is its mirror image
    stabilizer: Surface  # right horizontal stabilizer
    fin: Surface
    twin_fins: bool  # two fins at the stabilizer tips instead of one on top
    engine_mount: str  # "none" | "wing" | "tail"
    engine_span_fractions: tuple[float, ...]  # one per right-side engine (tail mount: 0.0)
    engine_radius: float
    engine_length: float


#: Per style: ranges of fuselage radius, wing half-span, root chord, leading-edge sweep
#: (deg), taper, dihedral (deg), and the wing's vertical position (in fuselage radii).
_STYLES = {
    "airliner": ((0.04, 0.065), (0.38, 0.55), (0.14, 0.24), (20, 38), (0.2, 0.45), (2, 7), (-0.55,)),
    "fighter": ((0.045, 0.07), (0.2, 0.33), (0.3, 0.42), (35, 58), (0.1, 0.35), (-5, 0), (0.0,)),
    "light": ((0.04, 0.06), (0.45, 0.75), (0.1, 0.17), (-3, 6), (0.5, 1.0), (1, 6), (-0.6, 0.65)),
}
#: How far (design units) a tail surface may reach behind the fuselage's end (z = -0.5).
_TAIL_OVERHANG = 0.04


def sample_params(rng: np.random.Generator) -> AirplaneParams:
    """Draw one airplane's parameters."""
    style = choice(rng, tuple(_STYLES), (0.4, 0.3, 0.3))
    radius_r, span_r, chord_r, sweep_r, taper_r, dihedral_r, heights = _STYLES[style]
    radius, span, chord = uniform(rng, *radius_r), uniform(rng, *span_r), uniform(rng, *chord_r)
    sweep, taper = math.radians(uniform(rng, *sweep_r)), uniform(rng, *taper_r)
    dihedral, wing_y = math.radians(uniform(rng, *dihedral_r)), choice(rng, heights)
    wing_z = uniform(rng, *{"airliner": (-0.05, 0.12), "fighter": (-0.12, -0.02)}.get(style, (0.05, 0.2)))
    floor = MIN_THICKNESS * max(1.0 + _TAIL_OVERHANG, 2 * span + 2 * radius)
    thickness_ratio = uniform(rng, 0.09, 0.14)
    tail_length = uniform(rng, 3.0, 5.5) * radius
    tail_rise = uniform(rng, 0.0, 0.6) * radius if style != "fighter" else 0.0
    stabilizer, fin, twin_fins = _sample_tail(rng, style, radius, tail_rise, floor)
    # Keep the wing root ahead of the stabilizers (fighters have long, far-back wings).
    wing_z = max(wing_z, stabilizer.root[2] + 0.02 + chord / 2)
    wing = Surface(
        root=(0.2 * radius, wing_y * radius, wing_z + chord / 2),
        direction=(math.cos(dihedral), math.sin(dihedral), 0.0),
        span=span,
        root_chord=chord,
        taper=taper,
        sweep=sweep,
        thickness_ratio=thickness_ratio,
        min_thickness=floor,
    )
    engine_mount, fractions = _sample_engines(rng, style)
    return AirplaneParams(
        style=style,
        radius=radius,
        squash=uniform(rng, 1.0, 1.15),
        nose_length=uniform(rng, 1.3, 3.5) * radius * (1.6 if style == "fighter" else 1.0),
        nose_shape="pointed" if style == "fighter" else choice(rng, ("round", "pointed"), (0.7, 0.3)),
        tail_length=tail_length,
        tail_rise=tail_rise,
        wing=wing,
        stabilizer=stabilizer,
        fin=fin,
        twin_fins=twin_fins,
        engine_mount=engine_mount,
        engine_span_fractions=fractions,
        engine_radius=max(uniform(rng, 0.45, 0.8) * radius, floor / 2),
        engine_length=uniform(rng, 0.1, 0.18),
    )


def _limit_sweep(root_le_z: float, span: float, chord: float, taper: float, sweep: float) -> float:
    """Reduce ``sweep`` so the tip's trailing edge stays within the tail overhang."""
    room = root_le_z - taper * chord - (-0.5 - _TAIL_OVERHANG)
    return max(min(sweep, math.atan2(room, span)), 0.0)


def _sample_tail(
    rng: np.random.Generator, style: str, radius: float, tail_rise: float, floor: float
) -> tuple[Surface, Surface, bool]:
    """Right horizontal stabilizer, (right) fin, and whether the fins are twin."""
    fin_chord, fin_taper = uniform(rng, 0.11, 0.2), uniform(rng, 0.3, 0.75)
    fin_root = (0.0, 0.8 * tail_rise, -0.5 + fin_chord + uniform(rng, 0.0, 0.03))
    fin_span = uniform(rng, 0.1, 0.2) + 0.5 * radius
    fin_sweep = _limit_sweep(fin_root[2], fin_span, fin_chord, fin_taper, math.radians(uniform(rng, 25, 50)))
    fin = Surface(fin_root, (0.0, 1.0, 0.0), fin_span, fin_chord, fin_taper, fin_sweep, 0.1, floor)
    t_tail = style != "fighter" and chance(rng, 0.25)
    twin_fins = style == "fighter" and chance(rng, 0.5)
    stab_chord = uniform(rng, 0.07, 0.13) * (1.4 if style == "fighter" else 1.0)
    stab_sweep = math.radians(uniform(rng, 15, 40))
    if t_tail:
        tip_le, tip_chord = surface_section(fin, 1.0)
        stab_root = (0.005, tip_le[1] - 0.01, tip_le[2] + 0.005)
        stab_chord = min(stab_chord, tip_chord * 1.3)
    else:
        stab_root = (0.2 * radius, 0.75 * tail_rise, -0.5 + stab_chord + uniform(rng, 0.0, 0.04))
    stab_dihedral = math.radians(uniform(rng, 0, 8))
    stab_span, stab_taper = uniform(rng, 0.1, 0.2), uniform(rng, 0.35, 0.7)
    stabilizer = Surface(
        root=stab_root,
        direction=(math.cos(stab_dihedral), math.sin(stab_dihedral), 0.0),
        span=stab_span,
        root_chord=stab_chord,
        taper=stab_taper,
        sweep=_limit_sweep(stab_root[2], stab_span, stab_chord, stab_taper, stab_sweep),
        thickness_ratio=0.1,
        min_thickness=floor,
    )
    if twin_fins:  # canted fins standing on the stabilizers, part-way out
        le, chord = surface_section(stabilizer, 0.5)
        cant = math.radians(uniform(rng, 5, 25))
        span = 0.7 * fin.span
        fin = Surface(
            root=(float(le[0]), float(le[1]), float(le[2])),
            direction=(math.sin(cant), math.cos(cant), 0.0),
            span=span,
            root_chord=chord,
            taper=fin.taper,
            sweep=_limit_sweep(float(le[2]), span, chord, fin.taper, fin.sweep),
            thickness_ratio=0.1,
            min_thickness=floor,
        )
    return stabilizer, fin, twin_fins


def _sample_engines(rng: np.random.Generator, style: str) -> tuple[str, tuple[float, ...]]:
    """Engine mount and the span fractions of the right wing's engines."""
    if style == "airliner":
        mount = choice(rng, ("wing", "tail"), (0.8, 0.2))
    elif style == "light":
        mount = choice(rng, ("none", "wing"), (0.6, 0.4))
    else:
        mount = "none"
    if mount == "tail":
        return mount, (0.0,)
    if mount == "none":
        return mount, ()
    if style == "airliner" and chance(rng, 0.4):
        return mount, (uniform(rng, 0.25, 0.35), uniform(rng, 0.55, 0.68))
    return mount, (uniform(rng, 0.25, 0.4),)


def build(p: AirplaneParams) -> list[MeshPart]:
    """Build the labelled parts of an airplane (design units, nose at +z)."""
    parts = [part("fuselage", _fuselage(p))]
    wing = surface(p.wing)
    parts += [part("wing", wing), part("wing", m.mirror_x(wing))]
    stab = surface(p.stabilizer)
    parts += [part("horizontal_stabilizer", stab), part("horizontal_stabilizer", m.mirror_x(stab))]
    fin = surface(p.fin)
    parts += [part("tail_fin", fin), part("tail_fin", m.mirror_x(fin))] if p.twin_fins else [part("tail_fin", fin)]
    parts += _engines(p)
    return parts


def _fuselage(p: AirplaneParams) -> m.Piece:
    r = p.radius
    z_nose = 0.5 - p.nose_length
    if p.nose_shape == "round":
        s = np.array([0.0, 0.35, 0.6, 0.8, 0.93])
        nose_z, nose_r = z_nose + s * p.nose_length, r * np.sqrt(1 - s**2)
    else:
        s = np.array([0.0, 0.3, 0.6, 0.85])
        nose_z, nose_r = z_nose + s * p.nose_length, r * (1 - s) ** 1.3 + 0.01 * s
    t = np.array([0.0, 0.3, 0.6, 0.85, 1.0])
    tail_z = -0.5 + t * p.tail_length
    tail_r = np.maximum(r * (0.25 + 0.75 * t**0.8), MIN_THICKNESS / 2)
    stations = np.concatenate([tail_z, nose_z]) + 0.5
    radii = np.concatenate([tail_r, nose_r])
    lateral = np.zeros((len(stations), 3))
    lateral[: len(t), 1] = p.tail_rise * (1 - t) ** 1.5
    # Around +z, the lathe's ring axes are u = -y, v = +x: a ring is p.squash * r tall
    # and r wide.
    return m.lathe(
        [0.0, 0.0, -0.5],
        [0.0, 0.0, 1.0],
        stations,
        radii * p.squash,
        20,
        lateral=lateral,
        squash=1.0 / p.squash,
        end_apex=1.0,
    )


def surface_section(s: Surface, frac: float) -> tuple[np.ndarray, float]:
    """Leading-edge point (3,) and chord of the section ``frac`` (0 root .. 1 tip) out."""
    chord = s.root_chord * (1 + (s.taper - 1) * frac)
    le = np.asarray(s.root, dtype=np.float64) + np.asarray(s.direction) * s.span * frac
    le[2] -= s.span * frac * math.tan(s.sweep)
    return le, chord


def surface(s: Surface) -> m.Piece:
    """Tapered, swept lifting surface with an airfoil section (see :class:`Surface`)."""
    out = np.asarray(s.direction, dtype=np.float64)
    back = np.array([0.0, 0.0, -1.0])
    normal = np.cross(back, out)  # thickness direction, perpendicular to chord and span
    normal /= np.linalg.norm(normal)
    rings = []
    for frac in (0.0, 1.0):
        le, chord = surface_section(s, frac)
        half_t = max(s.thickness_ratio * chord, s.min_thickness) / 2 / _HALF.max()
        upper = le + np.outer(_CHORD * chord, back) + np.outer(_HALF * half_t, normal)
        lower = le + np.outer(_CHORD * chord, back) - np.outer(_HALF * half_t, normal)
        rings.append(np.concatenate([upper, lower[:0:-1]]))
    return m.loft(np.stack(rings))


def _engines(p: AirplaneParams) -> list[MeshPart]:
    rn, ln = p.engine_radius, p.engine_length
    profile_t = np.array([0.0, 0.08, 0.3, 0.75, 1.0])
    profile_r = rn * np.array([0.85, 1.0, 1.0, 0.85, 0.6])
    parts: list[MeshPart] = []
    if p.engine_mount == "wing":
        w = p.wing
        for frac in p.engine_span_fractions:
            le, chord = surface_section(w, frac)
            half_t = max(w.thickness_ratio * chord, w.min_thickness) / 2
            centre = le + np.array([0.0, -half_t - 0.7 * rn, 0.45 * ln])
            nacelle = m.lathe(centre, [0.0, 0.0, -1.0], profile_t * ln, profile_r, 16, end_apex=1.15 * ln)
            parts += [part("engine", nacelle), part("engine", m.mirror_x(nacelle))]
    elif p.engine_mount == "tail":
        r = p.radius
        z = -0.5 + p.tail_length + 0.6 * ln
        centre = np.array([r + 1.1 * rn, 0.35 * r, z])
        nacelle = m.lathe(centre, [0.0, 0.0, -1.0], profile_t * ln, profile_r, 16, end_apex=1.15 * ln)
        pylon = m.box(
            [(r + 1.1 * rn) / 2, 0.35 * r, z - 0.5 * ln],
            [r + 1.1 * rn, max(0.6 * rn, p.wing.min_thickness), 0.4 * ln],
        )
        parts += [
            part("engine", nacelle, pylon),
            part("engine", m.mirror_x(nacelle), m.mirror_x(pylon)),
        ]
    return parts
