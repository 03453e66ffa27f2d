"""From a shape to a mesh: pick a backend, embed, mesh the field.

This is the glue the CLI, the editor server and the benchmarks use. It finds backends
through the plugin registry, so a third-party backend is used the same way.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from splice_core.errors import InvalidValueError
from splice_core.plugins import PluginRegistry
from splice_core.shape import PartShape


def default_checkpoint_dir() -> Path:
    """``splice_core/assets/checkpoints/default`` inside the installed package."""
    return Path(__file__).resolve().parent / "assets" / "checkpoints" / "default"


def load_model(checkpoint: str | os.PathLike[str] | None = None, device: str | None = None) -> Any:
    """Load a SPLICE checkpoint (safetensors + JSON; default: the bundled one)."""
    from splice_core.model.checkpoint import load_checkpoint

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
) -> Any:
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
    backend: Any,
    resolution: int = 128,
    method: str = "coarse_to_fine",
    split_parts: bool = False,
    **meshing_options: Any,
) -> Any:
    """Mesh a shape's occupancy field; faces coloured by the part each point attends to.

    Returns:
        :class:`splice_core.meshing.MeshResult` (``.mesh`` is a ``trimesh.Trimesh``).
    """
    from splice_core.meshing import mesh_field

    if shape.n_valid == 0:
        raise InvalidValueError("the shape has no valid parts to decode")
    return mesh_field(
        backend.field(shape, with_attention=True),
        resolution=resolution,
        method=method,
        split_parts=split_parts,
        **meshing_options,
    )
