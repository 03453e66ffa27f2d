"""The SPLICE network: part encoder, pose mixing, cross-attention decoder, checkpoints.

Public API::

    from splice_neural.model import ModelConfig, SpliceModel, load_checkpoint, save_checkpoint

    model = load_checkpoint()                       # the shipped default checkpoint
    z, g = model.encode(part_voxels, centroids, valid)    # (B,P,Z), (B,P,15)
    h = model.embed(z, g, valid)                    # (B,P,H)
    logits, attention = model.decode(h, valid, points)    # (B,N), (B,N,P)
    scripted = torch.jit.script(model.embed_decode())     # TorchScript embed + decode
"""

from splice_neural.model.checkpoint import (
    DEFAULT_CHECKPOINT_DIR,
    load_checkpoint,
    read_checkpoint_config,
    save_checkpoint,
)
from splice_neural.model.config import ModelConfig
from splice_neural.model.network import EmbedDecode, PartEncoding, SpliceModel
from splice_neural.model.rotation import axis_angle_to_matrix, quaternion_to_matrix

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
