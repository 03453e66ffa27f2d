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
from splice_core.precision import check_precision
from splice_core.shape import PartShape
from splice_neural.bundled import DEFAULT_CHECKPOINT_DIR, resolve_checkpoint


def default_checkpoint_dir() -> Path:
    """``splice_neural/assets/checkpoints/default`` inside the installed package."""
    return DEFAULT_CHECKPOINT_DIR


def load_model(checkpoint: str | os.PathLike[str] | None = None, device: str | None = None) -> Any:
    """Load a SPLICE checkpoint (safetensors + JSON): a folder, or a bundled name
    (``default``, ``fast``: :func:`~splice_neural.bundled.resolve_checkpoint`); None is
    the default one.

    The model's ``bf16_sign_flip_rate`` is the checkpoint's measured bf16 sign-flip share
    (:mod:`splice_neural.precision`; None when unmeasured), which ``--precision auto`` reads.
    """
    from splice_neural.model.checkpoint import load_checkpoint
    from splice_neural.precision import measured_sign_flip_rate

    directory = resolve_checkpoint(checkpoint)
    if not (directory / "config.json").is_file():
        raise InvalidValueError(f"{directory}: not a SPLICE checkpoint directory (no config.json)")
    model = load_checkpoint(directory, device=device or "cpu")
    model.bf16_sign_flip_rate = measured_sign_flip_rate(directory)
    return model


def make_backend(
    name: str = "eager",
    model: Any | None = None,
    checkpoint: str | os.PathLike[str] | None = None,
    device: str | None = None,
    registry: PluginRegistry | None = None,
    precision: str = "fp32",
    **options: Any,
) -> DecoderBackend:
    """Build backend ``name`` from the registry around ``model`` (or a loaded checkpoint).

    Args:
        precision: ``fp32``, ``bf16`` or ``auto`` (:mod:`splice_core.precision`); passed
            to the factory only when not ``fp32``, so backends without the option still
            build at the default.
    Raises:
        UnknownBackendError: no backend of that name is registered.
        InvalidValueError: an unknown precision, or one the backend cannot run.
    """
    registry = registry if registry is not None else PluginRegistry()
    factory = registry.backend_factory(name)
    if check_precision(precision) != "fp32":
        options["precision"] = precision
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
    follow_shape: bool = False,
    skip_empty: bool = True,
    **meshing_options: Any,
) -> Any:
    """Mesh a shape's occupancy field; faces coloured by the part each point attends to.

    Args:
        shape: the shape to mesh.
        backend: a decoder backend (:func:`make_backend`).
        resolution, method, split_parts: see :func:`splice_neural.meshing.mesh_field`.
        previous, previous_shape: the :class:`~splice_neural.meshing.MeshResult` of an
            earlier shape of the same edit session and that shape. When given (same
            resolution and bounds, a decoder whose attention is local, and a previous
            grid that kept its part weights, as every decode with such a decoder does),
            only the samples where the edited parts carry attention are re-evaluated
            (:mod:`splice_neural.meshing.incremental`); otherwise the shape is decoded
            in full.
        color_at: ``"grid"`` (default: part labels recorded while sampling, no extra
            queries), ``"faces"`` or ``"vertices"``.
        progress: show a tqdm counter of field queries on a terminal (stderr).
        follow_shape: grow the grid around parts that left the decoding box
            (:func:`~splice_neural.meshing.shape_grid.plan_grid`: the decoding box at
            ``resolution`` cells per axis plus whole cells of the same size), so an
            edited part is not cut at ±0.55; ``result.grid`` then has more than
            ``resolution + 1`` samples per axis when the shape needs them. False (the
            default): the fixed ``bounds`` (default the decoding box), so grids of
            different shapes line up sample for sample (what grid IoU needs).
        skip_empty: do not ask the decoder about space no part reaches (beyond 5 σ of
            every part, :mod:`splice_neural.meshing.empty_space`, or a decoder's nearer
            attention window, :func:`empty_sigmas`): those samples are
            ``EMPTY_LOGIT``. False: the network's own field everywhere, floaters far from
            the parts included.
        meshing_options: passed to :func:`~splice_neural.meshing.mesh_field`
            (``weight_bound`` sets the incremental update's bound).
    Returns:
        :class:`splice_neural.meshing.MeshResult` (``.mesh`` is a ``trimesh.Trimesh``).
    """
    from splice_neural.meshing import mesh_field
    from splice_neural.meshing.corner_grid import as_bounds
    from splice_neural.meshing.incremental import edit_columns

    if shape.n_valid == 0:
        raise InvalidValueError("the shape has no valid parts to decode")
    options = dict(meshing_options)
    grid_options = _grid_options(
        shape,
        resolution,
        method,
        options.pop("bounds", None),
        options.pop("coarse_resolution", None),
        follow_shape,
        skip_empty,
        empty_sigmas(backend),
    )
    local = bool(getattr(backend, "attention_is_local", False))
    # Keep the part weights so that the next edit can be an update.
    reuse: dict[str, Any] = {"record_weights": local}
    grid = getattr(previous, "grid", None)
    if (
        grid is not None
        and previous_shape is not None
        and local
        and grid.weights is not None
        and grid.spec.resolution == grid_options["resolution"]
        and (grid.labels is not None or color_at != "grid")
        and np.array_equal(as_bounds(grid_options["bounds"]), grid.spec.bounds)
    ):
        reuse.update(
            previous=grid,
            edit=edit_columns(previous_shape, shape),
            # With a window the update needs no flood fill (resample_after_edit).
            attention_window=attention_window(backend),
        )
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
            method=method,
            split_parts=split_parts,
            color_at=color_at,
            **reuse,
            **grid_options,
            **options,
        )
    finally:
        if bar is not None:
            bar.close()


def attention_window(backend: DecoderBackend) -> float:
    """``backend``'s decoder attention window R in σ (``ModelConfig.attention_window``),
    0 where it has none (or no distance bias, without which the window is off)."""
    config = getattr(getattr(backend, "model", None), "config", None)
    if not getattr(config, "attention_gaussian_bias", False):
        return 0.0
    return max(0.0, float(getattr(config, "attention_window", 0.0) or 0.0))


def empty_sigmas(backend: DecoderBackend) -> float:
    """How far from every part (in σ) :func:`decode_mesh` stops asking ``backend``'s
    decoder: :data:`~splice_neural.meshing.empty_space.EMPTY_SIGMAS`, or a decoder's
    attention window R where that is nearer. Beyond R σ of every part no part has any
    attention weight, so the field there is the same for every shape (the point's own
    encoding through the "nothing here" keys) and what it draws is a floater."""
    from splice_neural.meshing.empty_space import EMPTY_SIGMAS

    window = attention_window(backend)
    return EMPTY_SIGMAS if window <= 0 else min(EMPTY_SIGMAS, window)


def _grid_options(
    shape: PartShape,
    resolution: int,
    method: str,
    bounds: Any | None,
    coarse_resolution: int | None,
    follow_shape: bool,
    skip_empty: bool,
    sigmas: float,
) -> dict[str, Any]:
    """``resolution``, ``bounds``, ``coarse_resolution`` and ``skip`` for :func:`mesh_field`:
    the grid that follows the shape, else ``bounds`` (default: the decoding box); ``skip``
    marks what no part reaches (``skip_empty``) and, on a grown grid, what lies beyond the
    decoding box away from the parts that left it."""
    from splice_neural.meshing.coarse_to_fine import coarse_start
    from splice_neural.meshing.corner_grid import DEFAULT_BOUNDS, GridSpec
    from splice_neural.meshing.empty_space import empty_space
    from splice_neural.meshing.shape_grid import plan_grid, unreachable

    coarse = coarse_start(resolution) if coarse_resolution is None else coarse_resolution
    if bounds is not None and follow_shape:
        raise InvalidValueError("give bounds or follow_shape=True, not both")
    options: dict[str, Any] = {
        "resolution": resolution,
        "bounds": DEFAULT_BOUNDS if bounds is None else bounds,
        "coarse_resolution": coarse,
    }
    skip = None
    if follow_shape:
        plan = plan_grid(shape, resolution, coarse_resolution=coarse, method=method)
        if plan.grown:
            options = {
                "resolution": plan.resolution,
                "bounds": plan.bounds,
                "coarse_resolution": plan.coarse_resolution,
            }
            skip = unreachable(plan.spec, plan.escaping)
    if skip_empty:
        empty = empty_space(GridSpec(bounds=options["bounds"], resolution=options["resolution"]), shape, sigmas=sigmas)
        skip = empty if skip is None else skip | empty
    if skip is not None:
        options["skip"] = skip
    return options
