"""The SPLICE network: part encoder, pose mixing, cross-attention decoder, checkpoints.

Names import their module on first use (the config classes need no torch).

Public API::

    from splice_neural.model import ModelConfig, SpliceModel, load_checkpoint, save_checkpoint

    model = load_checkpoint()                       # the shipped default checkpoint
    z, g = model.encode(part_voxels, centroids, valid)    # (B,P,Z), (B,P,15)
    h = model.embed(z, g, valid)                    # (B,P,H)
    logits, attention = model.decode(h, valid, points)    # (B,N), (B,N,P)
    scripted = torch.jit.script(model.embed_decode())     # TorchScript embed + decode
"""

from typing import TYPE_CHECKING

from splice_core.lazy_exports import lazy_exports

_EXPORTS = {
    "DEFAULT_CHECKPOINT_DIR": "splice_neural.bundled",
    "EmbedDecode": ".network",
    "ModelConfig": ".config",
    "PartEncoding": ".network",
    "SpliceModel": ".network",
    "axis_angle_to_matrix": ".rotation",
    "load_checkpoint": ".checkpoint",
    "quaternion_to_matrix": ".rotation",
    "read_checkpoint_config": ".checkpoint",
    "save_checkpoint": ".checkpoint",
}
__all__ = [
    "DEFAULT_CHECKPOINT_DIR",
    "EmbedDecode",
    "ModelConfig",
    "PartEncoding",
    "SpliceModel",
    "axis_angle_to_matrix",
    "load_checkpoint",
    "quaternion_to_matrix",
    "read_checkpoint_config",
    "save_checkpoint",
]
__getattr__, __dir__ = lazy_exports(__name__, globals(), _EXPORTS)

if TYPE_CHECKING:
    from splice_neural.bundled import DEFAULT_CHECKPOINT_DIR
    from splice_neural.model.checkpoint import load_checkpoint, read_checkpoint_config, save_checkpoint
    from splice_neural.model.config import ModelConfig
    from splice_neural.model.network import EmbedDecode, PartEncoding, SpliceModel
    from splice_neural.model.rotation import axis_angle_to_matrix, quaternion_to_matrix
