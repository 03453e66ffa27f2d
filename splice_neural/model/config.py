"""Network hyper-parameters: one frozen, documented, JSON-serialisable config.

The defaults are the shipped scale (docs/architecture.md, "The network"): 32³ part grids, ``z`` of 128, decoder
width 128, 4 cross-attention layers with 8 heads. Everything the paper fixes (six
endpoints at radius 1.75, Fourier or SIREN encoding) is a field here, and so are the
ablation switches (raw Gaussian parameters, self-attention across parts).
"""

from __future__ import annotations

from typing import Any

import attrs
from attrs import validators as v

from splice_core.errors import InvalidValueError
from splice_core.geometry import ENDPOINT_RADIUS, PACKED_SIZE
from splice_core.known_fields import from_known_fields


def _power_of_two(instance: Any, attribute: attrs.Attribute, value: int) -> None:
    if value < 4 or value & (value - 1):
        raise InvalidValueError(f"{attribute.name} must be a power of two >= 4, got {value}")


def _positive(instance: Any, attribute: attrs.Attribute, value: float) -> None:
    if not value > 0:
        raise InvalidValueError(f"{attribute.name} must be > 0, got {value}")


@attrs.frozen(kw_only=True)
class ModelConfig:
    """Architecture of :class:`splice_neural.model.SpliceModel`.

    Serialise with :meth:`to_dict` / :meth:`from_dict` (plain JSON types only).
    """

    # --- part encoder -------------------------------------------------------------
    voxel_resolution: int = attrs.field(default=32, validator=_power_of_two)
    """Side ``R`` of each part's voxel grid (a cube of side 1.0 around the centroid)."""
    encoder_stem: str = attrs.field(default="patchify", validator=v.in_(("patchify", "conv")))
    """First stage at full resolution. ``"conv"``: 3x3x3 convolution + 2x max-pool (the
    paper). ``"patchify"``: a 2x2x2 convolution with stride 2 (lossless for a binary
    grid's 2x2x2 blocks), which halves the encoder's cost at 32³ on a CPU."""
    encoder_base_channels: int = attrs.field(default=8, validator=v.ge(1))
    """Channels of the first 3x3x3 convolution; doubled after every 2x max-pool."""
    encoder_max_channels: int = attrs.field(default=256, validator=v.ge(1))
    """Cap on convolution channels."""
    encoder_convs_per_level: int = attrs.field(default=1, validator=v.ge(1))
    """3x3x3 convolutions per resolution level (levels: R, R/2, ..., 2)."""
    encoder_feature_dim: int = attrs.field(default=256, validator=v.ge(1))
    """Width of the pooled 1³ feature the two heads read (a 1x1x1 convolution)."""
    latent_dim: int = attrs.field(default=128, validator=v.ge(1))
    """Size of the part shape code ``z`` (the head predicts its mean and log-variance)."""
    pose_global_scale: float = attrs.field(default=0.1, validator=_positive)
    """``λ`` in ``g = (c + t, λ·s, R(q))``: radii are ``λ·exp(head)``, so a zero head
    output means a standard deviation of ``λ`` (shape units)."""
    min_radius: float = attrs.field(default=0.004, validator=_positive)
    """Smooth floor on predicted radii (standard deviations), keeps the NLL finite."""

    # --- pose feature mixing ------------------------------------------------------
    pose_input: str = attrs.field(default="endpoints", validator=v.in_(("endpoints", "raw")))
    """``"endpoints"``: the six ellipsoid endpoints (18 numbers, the paper). ``"raw"``:
    the 15 packed Gaussian numbers (ablation)."""
    endpoint_radius: float = attrs.field(default=ENDPOINT_RADIUS, validator=_positive)
    """Endpoints lie at this many standard deviations along each principal axis."""
    encoding: str = attrs.field(default="fourier", validator=v.in_(("fourier", "siren")))
    """Coordinate encoding ``φ`` for points and endpoints: NeRF-style Fourier features
    (as in the authors' code) or a SIREN sine layer (as in the paper's text)."""
    point_frequencies: int = attrs.field(default=8, validator=v.ge(0))
    """Fourier octaves for query points (highest period 2/2^(F-1) shape units)."""
    pose_frequencies: int = attrs.field(default=6, validator=v.ge(0))
    """Fourier octaves for the pose input (endpoints or raw parameters)."""
    siren_omega: float = attrs.field(default=10.0, validator=_positive)
    """``ω0`` of the SIREN encoding."""
    pose_feature_dim: int = attrs.field(default=128, validator=v.ge(1))
    """Width ``D`` of the pose feature ``p_i = φ(v_i)``."""
    mixer_hidden_dim: int = attrs.field(default=256, validator=v.ge(1))
    """Hidden width of the 4-layer mixing MLP (LayerNorm, skip from its input)."""
    embed_dim: int = attrs.field(default=256, validator=v.ge(1))
    """Width of the part embedding ``h_i``."""
    part_self_attention_layers: int = attrs.field(default=0, validator=v.ge(0))
    """Ablation: self-attention blocks across part embeddings before decoding (0 = none,
    which is SPLICE's design; the paper argues against it)."""

    # --- decoder --------------------------------------------------------------------
    width: int = attrs.field(default=128, validator=v.ge(1))
    """Decoder width (query feature and ``h_x``)."""
    heads: int = attrs.field(default=8, validator=v.ge(1))
    """Attention heads; must divide ``width``."""
    cross_attention_layers: int = attrs.field(default=4, validator=v.ge(1))
    """Cross-attention blocks (points attend to parts; no self-attention among points)."""
    ffn_multiplier: int = attrs.field(default=2, validator=v.ge(1))
    """Hidden width of each block's feed-forward layer, as a multiple of ``width``."""
    occupancy_mlp_layers: int = attrs.field(default=4, validator=v.ge(2))
    """Linear layers of the final MLP on ``[φ(x); h_x]``."""
    attention_gaussian_bias: bool = True
    """Add ``-w_h · d²(x, g_i)`` (squared Mahalanobis distance of the query point to part
    i's Gaussian, learnable ``w_h >= 0`` per head and layer) to the attention scores.
    Not in the paper: a geometric prior that lets attention follow an edited Gaussian
    from the first step. The packed Gaussian then travels as the last 15 numbers of
    ``h``. False = the paper's decoder (pose reaches it only through ``h``)."""
    attention_local_features: bool = False
    """Experimental (not in the paper; needs ``attention_gaussian_bias``): the first
    cross-attention block also mixes, with its per-head attention weights, Fourier
    features of the query's coordinates in each part's Gaussian frame
    (``diag(1/r) Rᵀ (x - c)``), so the decoder sees "where am I inside this part"."""
    local_frequencies: int = attrs.field(default=5, validator=v.ge(0))
    """Fourier octaves of the part-frame coordinates (periods 8, 4, ... standard deviations)."""
    attention_window: float = attrs.field(default=0.0, validator=v.ge(0))
    """Experimental (needs ``attention_gaussian_bias``): 0 = off. Else ``R`` in standard
    deviations: part i's attention weight is multiplied by ``(1 - d_i²/R²)²`` and is
    masked where ``d_i >= R`` (0 on a GPU, at most e⁻⁸⁰ of the largest weight with the
    CPU's written-out softmax), and each head also attends to a learned "nothing here"
    key (its score and value per head), which takes all the weight where no part is
    within ``R``. A part then changes the field nowhere beyond ``R`` σ of its Gaussian, so
    an edit's stale region is the edited parts' ``R`` σ ellipsoids (before and after)."""
    attention_readout: str = attrs.field(default="mean", validator=v.in_(("mean", "last")))
    """Which attention weights ``decode`` returns (and the guiding loss supervises):
    ``"mean"`` averages over heads and all layers, ``"last"`` over heads of the last
    layer only."""

    def __attrs_post_init__(self) -> None:
        if self.width % self.heads:
            raise InvalidValueError(f"heads ({self.heads}) must divide width ({self.width})")
        if self.attention_local_features and not self.attention_gaussian_bias:
            raise InvalidValueError("attention_local_features needs attention_gaussian_bias")
        if self.attention_window > 0 and not self.attention_gaussian_bias:
            raise InvalidValueError("attention_window needs attention_gaussian_bias")

    @property
    def part_embedding_dim(self) -> int:
        """Width of ``h`` as ``embed`` returns it (``embed_dim``, plus the 15 packed
        Gaussian numbers with ``attention_gaussian_bias``: :mod:`.part_embedding`)."""
        return self.embed_dim + (PACKED_SIZE if self.attention_gaussian_bias else 0)

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON dictionary of all fields."""
        return attrs.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ModelConfig:
        """Inverse of :meth:`to_dict`; unknown keys are an error (names them)."""
        return from_known_fields(cls, data)
