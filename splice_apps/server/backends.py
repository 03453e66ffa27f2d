"""Which decoder the editor draws with: the trained checkpoint, a random stand-in, or boxes.

``splice serve`` asks :func:`build_backend`, and :func:`build_preview` for the faster
decoder whose meshes the page shows while the main one works; tests build their own
backends and hand them to :class:`~splice_apps.server.state.EditorState` directly.
"""

from __future__ import annotations

import os
from typing import Any

import attrs

from splice_core.backend import DecoderBackend
from splice_core.errors import InvalidValueError
from splice_core.plugins import PluginRegistry
from splice_neural.bundled import DEFAULT_CHECKPOINT_DIR, FAST_CHECKPOINT_DIR, resolve_checkpoint
from splice_neural.decoding import default_checkpoint_dir, load_model, make_backend

#: ``--backend`` value for the network-free ``proxy`` backend (:mod:`splice_backends.proxy`).
PROXY = "proxy"

#: ``--preview`` value that turns the preview decoder off.
NO_PREVIEW = "none"

#: A small decoder used, randomly initialised, when no checkpoint exists yet.
RANDOM_MODEL_SIZE: dict[str, Any] = {
    "voxel_resolution": 8,
    "encoder_feature_dim": 32,
    "pose_feature_dim": 32,
    "mixer_hidden_dim": 64,
    "embed_dim": 64,
    "width": 32,
    "heads": 4,
    "cross_attention_layers": 2,
    "point_frequencies": 6,
    "pose_frequencies": 4,
}


@attrs.frozen
class BackendChoice:
    """A built backend and what to tell the user about it.

    Attributes:
        backend: the backend object.
        label: a short description shown in the page (``eager · checkpoint``).
        warning: a warning to print loudly, or None.
        model: the network the backend decodes with (None for ``proxy``); the editor's
            import encodes with it, so imported codes are ones this decoder reads.
    """

    backend: DecoderBackend
    label: str
    warning: str | None = None
    model: Any = None


def random_model(latent_dim: int, seed: int = 0) -> Any:
    """A small randomly initialised :class:`SpliceModel` whose codes have ``latent_dim`` numbers."""
    from splice_neural.model.config import ModelConfig
    from splice_neural.model.network import SpliceModel
    from splice_neural.torch_state import torch_run_state

    with torch_run_state(seed=seed):
        return SpliceModel(ModelConfig(latent_dim=int(latent_dim), **RANDOM_MODEL_SIZE)).eval()


def build_backend(
    name: str,
    latent_dim: int,
    checkpoint: str | os.PathLike[str] | None = None,
    device: str | None = None,
    precision: str = "fp32",
) -> BackendChoice:
    """Backend ``name`` (a registered backend, or ``proxy``) around the checkpoint.

    When no checkpoint exists (``load_model`` raises :class:`InvalidValueError`), falls
    back to :func:`random_model` and says so in :attr:`BackendChoice.warning`.

    Args:
        name: ``eager``, ``torchscript``, another registered backend, or ``proxy``.
        latent_dim: the shape's code size (the random stand-in is built to match it).
        checkpoint: checkpoint folder (default: the bundled one).
        device: ``cpu``, ``cuda``, ... (default: automatic).
        precision: ``fp32``, ``bf16`` or ``auto`` (:mod:`splice_core.precision`); the
            label names the one in use.
    """
    if name == PROXY:
        return BackendChoice(PluginRegistry().create_backend(PROXY), "proxy · part boxes, no network")
    try:
        model = load_model(checkpoint, device=device)
    except InvalidValueError as error:
        where = checkpoint if checkpoint is not None else default_checkpoint_dir()
        warning = (
            f"NO TRAINED CHECKPOINT ({error}).\n"
            "Decoding with a RANDOMLY INITIALISED model: the mesh will be noise, not the shape. "
            f"Put a checkpoint in {where} (or pass --checkpoint DIR), or use --backend {PROXY} "
            "to draw each part as its Gaussian box."
        )
        model = random_model(latent_dim)
        backend = make_backend(name, model=model, device=device, precision=precision)
        label = f"{name}{_precision_note(backend)} · RANDOM model (no checkpoint)"
        return BackendChoice(backend, label, warning, model)
    backend = make_backend(name, model=model, device=device, precision=precision)
    return BackendChoice(backend, f"{name}{_precision_note(backend)} · checkpoint", model=model)


def build_preview(
    main: BackendChoice,
    name: str,
    preview: str | os.PathLike[str] | None,
    checkpoint: str | os.PathLike[str] | None = None,
    device: str | None = None,
    precision: str = "fp32",
) -> tuple[BackendChoice | None, str]:
    """The editor's preview decoder (or None) and a line saying what it is.

    Args:
        main: the main decoder (:func:`build_backend`).
        name: its backend name; the preview uses the same backend and precision.
        preview: a checkpoint folder or bundled name; ``none`` for no preview; None for
            the default: the bundled ``fast`` when the main checkpoint is the bundled
            ``default``, else no preview.
        checkpoint: the main checkpoint as given (None: the bundled default).
    Raises:
        InvalidValueError: ``preview`` is not a checkpoint, or it does not read the main
            checkpoint's codes (its part encoder or pose mixer differs).
    """
    from splice_neural.model.shared_codes import code_mismatch

    if str(preview) == NO_PREVIEW:
        return None, f"previews off (--preview {NO_PREVIEW})"
    if main.model is None or main.warning:
        return None, "no preview decoder (no trained main decoder)"
    if preview is None:
        if resolve_checkpoint(checkpoint).resolve() != DEFAULT_CHECKPOINT_DIR.resolve():
            return None, "no preview decoder (--preview CHECKPOINT adds one)"
        if not (FAST_CHECKPOINT_DIR / "config.json").is_file():
            return None, "no preview decoder (the bundled fast checkpoint is missing)"
        preview = "fast"
    model = load_model(preview, device=device)
    reason = code_mismatch(main.model, model)
    if reason:
        raise InvalidValueError(
            f"--preview {preview}: it does not read the main checkpoint's codes ({reason}); "
            "give one distilled from it (splice distill) or --preview none"
        )
    backend = make_backend(name, model=model, device=device, precision=precision)
    label = f"{name}{_precision_note(backend)} · {preview}"
    return BackendChoice(backend, label, model=model), f"previews decode with {preview} ({resolve_checkpoint(preview)})"


def _precision_note(backend: DecoderBackend) -> str:
    """`` bf16`` for a backend decoding in bf16; nothing for fp32 (the reference)."""
    return " bf16" if getattr(backend, "precision", "fp32") == "bf16" else ""
