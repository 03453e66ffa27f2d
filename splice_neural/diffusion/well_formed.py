"""Whether a generated shape is well formed: enough parts, none piercing a flat one, and
a decoded mesh in one piece, without parts drawn twice.

The diffusion model sometimes draws a set whose parts do not meet (a leg floating under
a seat, a stray slab), that has too few parts, or with a bar standing up through the
seat (:mod:`.piercing`), or a cluster of near-identical parts on top of each other
(:mod:`.coincident`). :func:`~splice_neural.diffusion.
generate_shapes` takes a check and draws the shapes it refuses again
(``splice generate --tries``); :class:`WellFormedCheck` is the one the command line uses.
"""

from __future__ import annotations

import math
from typing import Any

import attrs

from splice_core.shape import PartShape
from splice_neural.diffusion.coincident import MAX_COINCIDENT_PAIRS, coincident_pairs
from splice_neural.diffusion.piercing import piercing_pairs
from splice_neural.diffusion_defaults import (
    WELL_FORMED_CHECK_RESOLUTION,
    WELL_FORMED_LARGEST_SHARE,
    WELL_FORMED_MIN_PARTS,
)

#: The bundled decoder the default check meshes with.
CHECK_CHECKPOINT = "fast"


@attrs.frozen
class WellFormedCheck:
    """``check(shape) -> bool``: at least ``min_parts`` valid parts, no part piercing a
    flat one (with ``no_piercing``; :func:`~splice_neural.diffusion.piercing.piercing_pairs`,
    on the Gaussians, before any decoding), at most ``max_coincident_pairs`` pairs of
    coinciding parts (:func:`~splice_neural.diffusion.coincident.coincident_pairs`; None:
    any number) and at least ``largest_share`` of the mesh area
    (``backend`` at ``resolution``³) in one component.

    Attributes:
        backend: a decoder backend of the codes the diffusion model draws.
        resolution: meshing grid, cells per axis.
        min_parts: fewest valid parts.
        largest_share: least share of the area in the largest connected component.
        no_piercing: refuse a shape with a part piercing a flat one.
        max_coincident_pairs: refuse a shape with more pairs of coinciding parts.
    """

    backend: Any
    resolution: int = attrs.field(default=WELL_FORMED_CHECK_RESOLUTION, validator=attrs.validators.ge(8))
    min_parts: int = attrs.field(default=WELL_FORMED_MIN_PARTS, validator=attrs.validators.ge(1))
    largest_share: float = attrs.field(default=WELL_FORMED_LARGEST_SHARE)
    no_piercing: bool = True
    max_coincident_pairs: int | None = MAX_COINCIDENT_PAIRS

    def __call__(self, shape: PartShape) -> bool:
        from splice_neural.decoding import decode_mesh
        from splice_neural.meshing.fragments import mesh_fragments

        if shape.n_valid < self.min_parts:
            return False
        if self.no_piercing and piercing_pairs(shape):
            return False
        if self.max_coincident_pairs is not None and len(coincident_pairs(shape)) > self.max_coincident_pairs:
            return False
        mesh = decode_mesh(shape, self.backend, resolution=self.resolution).mesh
        share = mesh_fragments(mesh)["largest_area_fraction"]
        return math.isfinite(share) and share >= self.largest_share


def well_formed_check(
    checkpoint: Any = CHECK_CHECKPOINT, resolution: int = WELL_FORMED_CHECK_RESOLUTION
) -> WellFormedCheck:
    """The check with a decoder loaded from ``checkpoint`` (a folder or a bundled name;
    default the bundled ``fast``, whose codes are the default checkpoint's)."""
    from splice_neural.decoding import load_model

    return _check_with(load_model(checkpoint), resolution)


def well_formed_check_for(model: Any, resolution: int = WELL_FORMED_CHECK_RESOLUTION) -> WellFormedCheck:
    """The check for codes of SPLICE ``model``: with the bundled ``fast`` decoder where it
    reads them (it was distilled from the default checkpoint), else with ``model`` itself."""
    from splice_neural.decoding import load_model
    from splice_neural.model.shared_codes import code_mismatch

    fast = load_model(CHECK_CHECKPOINT)
    return _check_with(model if code_mismatch(model, fast) else fast, resolution)


def _check_with(model: Any, resolution: int) -> WellFormedCheck:
    """The check meshing with ``model`` on the CPU's eager backend."""
    from splice_neural.decoding import make_backend

    return WellFormedCheck(make_backend("eager", model=model, device="cpu", precision="auto"), resolution)
