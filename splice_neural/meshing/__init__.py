"""Meshing: sample a field on a grid (dense or coarse-to-fine), extract a part-coloured
mesh, export it.

Everything is written against :data:`FieldFn`, so any decoder backend, or an analytic
field (:mod:`.analytic`), plugs in.
"""

from splice_neural.meshing.coarse_to_fine import coarse_to_fine_logits
from splice_neural.meshing.corner_grid import DEFAULT_BOUNDS, GridLogits, GridSpec, dense_logits
from splice_neural.meshing.export import export_mesh
from splice_neural.meshing.field import DEFAULT_BATCH_SIZE, FieldFn, FieldSamples, evaluate_field
from splice_neural.meshing.mesh import MeshResult, mesh_field, sample_grid
from splice_neural.meshing.palette import PART_PALETTE, part_colors
from splice_neural.meshing.surface import extract_surface

__all__ = [
    "DEFAULT_BATCH_SIZE",
    "DEFAULT_BOUNDS",
    "PART_PALETTE",
    "FieldFn",
    "FieldSamples",
    "GridLogits",
    "GridSpec",
    "MeshResult",
    "coarse_to_fine_logits",
    "dense_logits",
    "evaluate_field",
    "export_mesh",
    "extract_surface",
    "mesh_field",
    "part_colors",
    "sample_grid",
]
