"""From a shape to a mesh: pick a backend, embed, mesh the field.

This is the glue the CLI, the editor server and the benchmarks use. It finds backends
through the plugin registry, so a third-party backend is used the same way.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from splice_core.backend import DecoderBackend
from splice_core.errors import InvalidValueError
from splice_core.plugins import PluginRegistry
from splice_core.shape import PartShape
from splice_neural.bundled import DEFAULT_CHECKPOINT_DIR


def default_checkpoint_dir() -> Path:
    """``splice_neural/assets/checkpoints/default`` inside the installed package."""
    return DEFAULT_CHECKPOINT_DIR


def load_model(checkpoint: str | os.PathLike[str] | None = None, device: str | None = None) -> Any:
    """Load a SPLICE checkpoint (safetensors + JSON; default: the bundled one)."""
    from splice_neural.model.checkpoint import load_checkpoint

    directory = Path(checkpoint) if checkpoint is not None else default_checkpoint_dir()
    if not (directory / "config.json").is_file():
        raise InvalidValueError(f"{directory}: not a SPLICE checkpoint directory (no config.json)")
    return load_checkpoint(directory, device=device or "cpu")


def make_backend(
    name: str = "eager",
    model: Any | None = None,
    checkpoint: str | os.PathLike[str] | None = None,
    device: str | None = None,
    registry: PluginRegistry | None = None,
    **options: Any,
) -> DecoderBackend:
    """Build backend ``name`` from the registry around ``model`` (or a loaded checkpoint).

    Raises:
        UnknownBackendError: no backend of that name is registered.
    """
    registry = registry if registry is not None else PluginRegistry()
    factory = registry.backend_factory(name)
    if model is None:
        model = load_model(checkpoint, device=None)
    return factory(model, device=device, **options)


def decode_mesh(
    shape: PartShape,
    backend: DecoderBackend,
    resolution: int = 128,
    method: str = "coarse_to_fine",
    split_parts: bool = False,
    *,
    previous: Any | None = None,
    previous_shape: PartShape | None = None,
    color_at: str = "grid",
    progress: bool = False,
    **meshing_options: Any,
) -> Any:
    """Mesh a shape's occupancy field; faces coloured by the part each point attends to.

    Args:
        shape: the shape to mesh.
        backend: a decoder backend (:func:`make_backend`).
        resolution, method, split_parts: see :func:`splice_neural.meshing.mesh_field`.
        previous, previous_shape: the :class:`~splice_neural.meshing.MeshResult` of an
            earlier shape of the same edit session and that shape. When given (same
            resolution and bounds, and a decoder whose attention is local), only the
            region the edit can have changed is re-evaluated
            (:mod:`splice_neural.meshing.incremental`).
        color_at: ``"grid"`` (default: part labels recorded while sampling, no extra
            queries), ``"faces"`` or ``"vertices"``.
        progress: show a tqdm counter of field queries on a terminal (stderr).
    Returns:
        :class:`splice_neural.meshing.MeshResult` (``.mesh`` is a ``trimesh.Trimesh``).
    """
    from splice_neural.meshing import DEFAULT_BOUNDS, mesh_field
    from splice_neural.meshing.corner_grid import as_bounds
    from splice_neural.meshing.incremental import edit_stale_region

    if shape.n_valid == 0:
        raise InvalidValueError("the shape has no valid parts to decode")
    reuse: dict[str, Any] = {}
    grid = getattr(previous, "grid", None)
    if (
        grid is not None
        and previous_shape is not None
        and grid.spec.resolution == resolution
        and (grid.labels is not None or color_at != "grid")
        and getattr(backend, "attention_is_local", False)
    ):
        bounds = as_bounds(meshing_options.get("bounds", DEFAULT_BOUNDS))
        if np.array_equal(bounds, grid.spec.bounds):
            reuse = {"previous": grid, "stale": edit_stale_region(grid.spec, previous_shape, shape)}
    field = backend.field(shape, with_attention=True)
    bar = None
    if progress:
        from tqdm import tqdm

        # disable=None: silent when stderr is not a terminal (logs, CI)
        bar = tqdm(desc=f"decoding {resolution}³", unit="pt", unit_scale=True, disable=None, leave=False)
        inner = field

        def field(points: np.ndarray) -> Any:
            out = inner(points)
            bar.update(len(points))
            return out

    try:
        return mesh_field(
            field,
            resolution=resolution,
            method=method,
            split_parts=split_parts,
            color_at=color_at,
            **reuse,
            **meshing_options,
        )
    finally:
        if bar is not None:
            bar.close()
