"""Whether two networks read the same part codes (one can stand in for the other's decoder).

A distilled checkpoint (:mod:`splice_neural.train.distill`) keeps its teacher's part
encoder and pose mixer bit for bit, so a shape encoded or saved with one decodes with
either. Anything else (another training run) turns the same ``z`` and ``g`` into other
part embeddings, and its mesh of a shape is not that shape.
"""

from __future__ import annotations

import torch

from splice_neural.model.network import SpliceModel

#: The modules that turn ``(z, g)`` into the embeddings the decoder attends to.
CODE_MODULES = ("encoder", "mixer")


def code_mismatch(model: SpliceModel, other: SpliceModel) -> str | None:
    """Why ``other`` does not read ``model``'s codes, or None when it does.

    Compares the code size and every tensor of :data:`CODE_MODULES` exactly.
    """
    if model.config.latent_dim != other.config.latent_dim:
        return f"codes of {other.config.latent_dim} numbers, not {model.config.latent_dim}"
    for module in CODE_MODULES:
        ours, theirs = getattr(model, module).state_dict(), getattr(other, module).state_dict()
        if ours.keys() != theirs.keys():
            return f"its {module} has other layers"
        for name, value in ours.items():
            if value.shape != theirs[name].shape or not torch.equal(value, theirs[name].to(value.device)):
                return f"its {module} differs ({module}.{name})"
    return None
