"""From a segmented mesh (or a prepared training record) to an editable ``PartShape``."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import attrs
import numpy as np
import torch

from splice_core.errors import InvalidValueError
from splice_core.shape import PartShape


def encode_record(model: Any, record: Any, name: str = "") -> PartShape:
    """Encode a :class:`splice_neural.data.TrainingRecord` with ``model``'s part encoder.

    Every part gets its mean code ``z`` (dim_z,) and its predicted Gaussian ``g``; labels
    come from the record.
    """
    resolution = model.config.voxel_resolution
    if record.part_voxels.shape[-1] != resolution:
        raise InvalidValueError(
            f"record voxels are {record.part_voxels.shape[-1]}³ but the model expects {resolution}³"
        )
    device = next(model.parameters()).device
    voxels = torch.from_numpy(np.ascontiguousarray(record.part_voxels)).float()[None].to(device)
    centroids = torch.from_numpy(np.asarray(record.part_centroids, np.float32))[None].to(device)
    valid = torch.ones(1, voxels.shape[1], dtype=torch.bool, device=device)
    with torch.inference_mode():
        z, g = model.encode(voxels, centroids, valid)
    metadata = {"name": name or Path(str(record.source)).stem, "category": record.category, "source": record.source}
    return PartShape.from_arrays(
        z[0].float().cpu().numpy(),
        g[0].double().cpu().numpy(),
        labels=list(record.part_labels),
        metadata=metadata,
    )


def encode_mesh(model: Any, mesh: Any, seed: int = 0, fit: Any | None = None, progress: bool = False) -> PartShape:
    """Voxelize a canonical-frame :class:`~splice_neural.data.SegmentedMesh` and encode it.

    Args:
        fit: a :class:`~splice_neural.fitting.FitConfig` to fit the codes to the mesh
            after encoding (None: the encoder's codes as they are).
        progress: show the fit's progress bar on a terminal.
    """
    from splice_neural.data import build_record

    record = build_record(
        mesh,
        voxel_resolution=model.config.voxel_resolution,
        rng=np.random.default_rng(seed),
        distance_grids=fit is not None and getattr(fit, "targets", "voxels") != "voxels",
    )
    shape = encode_record(model, record)
    if mesh.part_names:  # before fitting, which keeps everything but the codes
        named = zip(shape, mesh.part_names, strict=True)
        shape = shape.replace_parts({i: attrs.evolve(part, name=name) for i, (part, name) in enumerate(named)})
    if fit is None:
        return shape
    from splice_neural.fitting import fit_shape

    return fit_shape(model, shape, record, fit, progress=progress).shape


def encode_file(
    model: Any,
    path: str | os.PathLike[str],
    fit: Any | None = None,
    progress: bool = False,
    *,
    segment: str | None = None,
    split_components: bool = False,
) -> PartShape:
    """Load any supported segmented mesh (``.npz`` of the real set, a PartNet folder,
    GLB/GLTF scene, OBJ with groups), bring it to the canonical frame, encode it, and
    fit the codes to it when ``fit`` (a :class:`~splice_neural.fitting.FitConfig`) is given.

    ``segment`` and ``split_components`` re-segment the mesh first
    (:func:`~splice_neural.data.import_mesh.load_import_mesh`)."""
    from splice_neural.data.import_mesh import load_import_mesh

    mesh = load_import_mesh(path, segment=segment, split=split_components)
    return encode_imported(model, mesh, path, fit=fit, progress=progress)


def encode_imported(
    model: Any, mesh: Any, path: str | os.PathLike[str], fit: Any | None = None, progress: bool = False
) -> PartShape:
    """:func:`encode_mesh` of a canonical mesh loaded from ``path``, named after the file."""
    shape = encode_mesh(model, mesh, fit=fit, progress=progress)
    return shape.with_metadata(name=Path(path).stem, source=str(path))
