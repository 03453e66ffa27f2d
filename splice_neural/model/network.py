"""The SPLICE network: ``encode`` -> (edit) -> ``embed`` -> ``decode``.

Inference is split so a backend can cache part embeddings and script the decoder:

* :meth:`SpliceModel.encode` — part voxels -> ``z`` (the mean code) and packed ``g``;
* :meth:`SpliceModel.embed` — ``(z, g, valid)`` -> ``h`` (per part, no cross-part mixing);
* :meth:`SpliceModel.decode` — ``(h, valid, points)`` -> occupancy logits and attention.

:class:`EmbedDecode` bundles the last two as one TorchScript-able module.

Shapes: ``Z = config.latent_dim``; ``H = config.part_embedding_dim`` (``embed_dim``, plus
the 15 packed Gaussian numbers when ``attention_gaussian_bias`` is on — treat ``h`` as
opaque). ``attention`` rows sum to 1 over the valid parts.
"""

from __future__ import annotations

import attrs
import torch
from torch import nn

from splice_neural.model.config import ModelConfig
from splice_neural.model.decoder import OccupancyDecoder
from splice_neural.model.encoder import PartEncoder, split_pose
from splice_neural.model.mixer import PoseMixer
from splice_neural.model.pose import gaussian_from_pose_head


@attrs.frozen(eq=False)
class PartEncoding:
    """Encoder output for a padded batch of shapes.

    Attributes:
        mean: (B, P, Z) mean of ``z`` (the code used at inference).
        log_variance: (B, P, Z) log-variance of ``z``.
        gaussian: (B, P, 15) packed Gaussian ``g`` in shape coordinates, float32.
    Padded (invalid) parts hold zeros.
    """

    mean: torch.Tensor
    log_variance: torch.Tensor
    gaussian: torch.Tensor


class EmbedDecode(nn.Module):
    """``forward(z, g_packed, valid, points) -> (logits (B, N), attention (B, N, P))``.

    Shares its sub-modules with the :class:`SpliceModel` it came from. Scriptable with
    ``torch.jit.script``; :meth:`embed` and :meth:`decode` are exported too.
    """

    def __init__(self, mixer: PoseMixer, decoder: OccupancyDecoder) -> None:
        super().__init__()
        self.mixer = mixer
        self.decoder = decoder

    @torch.jit.export
    def embed(self, z: torch.Tensor, g_packed: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        """z (B, P, Z), g_packed (B, P, 15), valid (B, P) bool -> h (B, P, H)."""
        return self.mixer(z, g_packed, valid)

    @torch.jit.export
    def decode(
        self, h: torch.Tensor, valid: torch.Tensor, points: torch.Tensor, attention_parts: int = 0
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """h (B, P, H), valid (B, P), points (B, N, 3) -> logits (B, N), attention (B, N, P);
        ``attention_parts`` K > 0: each point attends to its K nearest parts only."""
        return self.decoder(h, valid, points, attention_parts)

    def forward(
        self, z: torch.Tensor, g_packed: torch.Tensor, valid: torch.Tensor, points: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        return self.decoder(self.mixer(z, g_packed, valid), valid, points)


class SpliceModel(nn.Module):
    """Part encoder + pose mixer + cross-attention decoder (see module docstring)."""

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        self.config = config
        #: Measured bf16-vs-fp32 sign-flip share of these weights (set by the checkpoint
        #: loader from :mod:`splice_neural.precision`); None: unmeasured.
        self.bf16_sign_flip_rate: float | None = None
        self.encoder = PartEncoder(config)
        self.mixer = PoseMixer(config)
        self.decoder = OccupancyDecoder(config)

    def encode_distribution(
        self, part_voxels: torch.Tensor, centroids: torch.Tensor, valid: torch.Tensor
    ) -> PartEncoding:
        """Encode the valid parts of a padded batch (padded slots are not run).

        Args:
            part_voxels: (B, P, R, R, R) bool/float, each part in a unit cube around
                its centroid.
            centroids: (B, P, 3) voxel centroids ``c`` in shape coordinates.
            valid: (B, P) bool.
        Returns:
            :class:`PartEncoding`; the Gaussian is computed in float32.
        """
        batch, parts = valid.shape
        flat_valid = valid.reshape(-1)
        resolution = part_voxels.shape[-1]
        voxels = part_voxels.reshape(batch * parts, resolution, resolution, resolution)
        mean_v, log_var_v, pose_v = self.encoder(voxels[flat_valid])
        latent = self.config.latent_dim
        mean = mean_v.new_zeros(batch * parts, latent)
        log_variance = log_var_v.new_zeros(batch * parts, latent)
        mean[flat_valid] = mean_v
        log_variance[flat_valid] = log_var_v
        offset, log_scale, quaternion = split_pose(pose_v.float())
        device_type = centroids.device.type
        with torch.autocast(device_type=device_type, enabled=False):
            g_valid = gaussian_from_pose_head(
                centroids.reshape(batch * parts, 3)[flat_valid].float(),
                offset,
                log_scale,
                quaternion,
                global_scale=self.config.pose_global_scale,
                min_radius=self.config.min_radius,
            )
        gaussian = g_valid.new_zeros(batch * parts, g_valid.shape[-1])
        gaussian[flat_valid] = g_valid
        return PartEncoding(
            mean=mean.reshape(batch, parts, latent),
            log_variance=log_variance.reshape(batch, parts, latent),
            gaussian=gaussian.reshape(batch, parts, -1),
        )

    def encode(
        self, part_voxels: torch.Tensor, centroids: torch.Tensor, valid: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """part_voxels (B, P, R, R, R), centroids (B, P, 3), valid (B, P) ->
        z (B, P, Z) (the mean code), g_packed (B, P, 15) float32."""
        encoding = self.encode_distribution(part_voxels, centroids, valid)
        return encoding.mean, encoding.gaussian

    def embed(self, z: torch.Tensor, g_packed: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        """z (B, P, Z), g_packed (B, P, 15), valid (B, P) -> h (B, P, H)."""
        return self.mixer(z, g_packed, valid)

    def decode(
        self, h: torch.Tensor, valid: torch.Tensor, points: torch.Tensor, attention_parts: int = 0
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """h (B, P, H), valid (B, P), points (B, N, 3) -> logits (B, N), attention (B, N, P);
        ``attention_parts`` K > 0: each point attends to its K nearest parts only."""
        return self.decoder(h, valid, points, attention_parts)

    def embed_decode(self) -> EmbedDecode:
        """The embed + decode path as one module (shares weights), for TorchScript."""
        return EmbedDecode(self.mixer, self.decoder)

    def forward(
        self,
        part_voxels: torch.Tensor,
        centroids: torch.Tensor,
        valid: torch.Tensor,
        points: torch.Tensor,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Reconstruct without edits: -> logits (B, N), attention (B, N, P)."""
        z, g_packed = self.encode(part_voxels, centroids, valid)
        return self.decode(self.embed(z, g_packed, valid), valid, points)
