"""Encoding the autoencoder's training set into part sets for diffusion training.

Written against :class:`splice_neural.model.SpliceModel` (``encode(part_voxels, centroids,
valid) -> z (B, P, Z), g (B, P, 15)``) and training records with ``part_voxels`` (P, R,
R, R), ``part_centroids`` (P, 3), ``part_labels`` and optionally ``source`` /
``category`` (``splice_neural.data.record.TrainingRecord`` or the synthetic stand-in).
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from splice_core.shape import PartShape


@torch.no_grad()
def encode_record(model: Any, record: Any, device: str | torch.device = "cpu") -> PartShape:
    """Encode one record's parts -> a ``PartShape`` (mean codes, labelled parts)."""
    voxels = torch.as_tensor(np.asarray(record.part_voxels), device=device)[None]
    centroids = torch.as_tensor(np.asarray(record.part_centroids, dtype=np.float32), device=device)[None]
    valid = torch.ones(centroids.shape[:2], dtype=torch.bool, device=device)
    z, g = model.encode(voxels, centroids, valid)
    labels = list(getattr(record, "part_labels", None) or [None] * z.shape[1])
    metadata = {
        key: str(value) for key in ("source", "category") if (value := getattr(record, key, None)) not in (None, "")
    }
    return PartShape.from_arrays(
        z[0].float().cpu().numpy(), g[0].double().cpu().numpy(), labels=labels, metadata=metadata
    )


def encode_training_set(
    model: Any, dataset: Iterable[Any], device: str | torch.device = "cpu", progress: bool = False
) -> list[PartShape]:
    """Encode every record of ``dataset`` with the SPLICE autoencoder ``model``.

    Args:
        model: a ``SpliceModel`` (e.g. ``splice_neural.model.checkpoint.load_checkpoint(dir)``).
        dataset: iterable of training records (see module docstring).
        device: where to run the encoder.
        progress: show a tqdm bar.
    Returns:
        one ``PartShape`` per record, parts in record order, all valid.
    """
    was_training = model.training
    model.eval()
    try:
        return [encode_record(model, record, device) for record in tqdm(dataset, disable=not progress, desc="encode")]
    finally:
        model.train(was_training)
