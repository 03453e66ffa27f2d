"""``PartShape``: an immutable set of parts plus metadata."""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping, Sequence
from types import MappingProxyType
from typing import Any

import attrs
import numpy as np

from splice_core.errors import InvalidValueError, PartIndexError
from splice_core.gaussian import Gaussian
from splice_core.geometry import PACKED_SIZE
from splice_core.part import Part

#: Most parts a shape may hold (valid or deleted). Real shapes have tens; the cap keeps a
#: repeated ``copy parts=*`` or a forged file from growing a session without bound
#: (a part is ~1 KB in memory; decoding cost grows with the part count).
MAX_PARTS = 1024


def _parts(value: Iterable[Part]) -> tuple[Part, ...]:
    parts = tuple(value)
    if len(parts) > MAX_PARTS:
        raise InvalidValueError(f"PartShape.parts: {len(parts)} parts, more than the {MAX_PARTS} a shape may hold")
    for index, part in enumerate(parts):
        if not isinstance(part, Part):
            raise InvalidValueError(f"PartShape.parts[{index}]: expected a Part, got {type(part).__name__}")
    dims = {part.z.shape[0] for part in parts}
    if len(dims) > 1:
        raise InvalidValueError(f"PartShape.parts: all latent codes must share one size, got sizes {sorted(dims)}")
    return parts


def _metadata(value: Mapping[str, Any] | None) -> Mapping[str, str]:
    items = {} if value is None else dict(value)
    for key, item in items.items():
        if not isinstance(key, str) or not isinstance(item, str | int | float | bool):
            raise InvalidValueError(f"PartShape.metadata[{key!r}]: keys must be str and values plain scalars")
    return MappingProxyType({key: str(item) for key, item in items.items()})


def _metadata_eq(a: Mapping[str, str], b: Mapping[str, str]) -> bool:
    return dict(a) == dict(b)


@attrs.frozen
class PartShape:
    """An immutable tuple of parts.

    Edits return new shapes; parts an edit does not touch are shared, not copied.

    Attributes:
        parts: the parts, indexable; deleted parts stay in place with ``valid=False``.
        metadata: read-only ``str -> str`` mapping (``name``, ``category``, ...).
    """

    parts: tuple[Part, ...] = attrs.field(converter=_parts)
    metadata: Mapping[str, str] = attrs.field(factory=dict, converter=_metadata, eq=attrs.cmp_using(eq=_metadata_eq))

    def __len__(self) -> int:
        return len(self.parts)

    def __iter__(self) -> Iterator[Part]:
        return iter(self.parts)

    def __getitem__(self, index: int) -> Part:
        return self.parts[self.check_index(index)]

    @property
    def dim_z(self) -> int | None:
        """Latent size, or None for a shape with no parts."""
        return self.parts[0].z.shape[0] if self.parts else None

    @property
    def labels(self) -> tuple[str | None, ...]:
        """One label (or None) per part."""
        return tuple(part.label for part in self.parts)

    @property
    def valid_indices(self) -> tuple[int, ...]:
        return tuple(i for i, part in enumerate(self.parts) if part.valid)

    @property
    def n_valid(self) -> int:
        return len(self.valid_indices)

    def check_index(self, index: int) -> int:
        """Normalise a (possibly negative) part index, raising :class:`PartIndexError`."""
        if isinstance(index, bool) or not isinstance(index, int | np.integer):
            raise PartIndexError(f"part index must be an integer, got {index!r}")
        n = len(self.parts)
        if not -n <= index < n:
            raise PartIndexError(f"part index {index} out of range: the shape has {n} parts (0..{n - 1})")
        return int(index) % n

    def replace_parts(self, replacements: Mapping[int, Part]) -> PartShape:
        """A new shape with some parts swapped; the others are shared."""
        parts = list(self.parts)
        for index, part in replacements.items():
            parts[self.check_index(index)] = part
        return attrs.evolve(self, parts=parts)

    def append_parts(self, parts: Sequence[Part]) -> PartShape:
        return attrs.evolve(self, parts=self.parts + tuple(parts))

    def compact(self) -> PartShape:
        """Drop invalid (deleted) parts. Indices of later parts shift down."""
        return attrs.evolve(self, parts=[part for part in self.parts if part.valid])

    def with_metadata(self, **items: str) -> PartShape:
        return attrs.evolve(self, metadata={**self.metadata, **items})

    def to_padded(self, max_parts: int | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Arrays the networks take, padded to ``max_parts``.

        Returns:
            z: (max_parts, dim_z) float32, zeros in padding.
            g: (max_parts, 15) float32 packed Gaussians, identity-like pose in padding.
            valid: (max_parts,) bool, False for deleted parts and padding.
        """
        if not self.parts:
            raise InvalidValueError("to_padded: the shape has no parts")
        n = len(self.parts) if max_parts is None else max_parts
        if n < len(self.parts):
            raise InvalidValueError(f"to_padded: max_parts={n} is smaller than the {len(self.parts)} parts")
        z = np.zeros((n, self.dim_z), dtype=np.float32)
        g = np.tile(_PADDING_POSE.pack().astype(np.float32), (n, 1))
        valid = np.zeros(n, dtype=bool)
        for i, part in enumerate(self.parts):
            z[i] = part.z
            g[i] = part.g.pack()
            valid[i] = part.valid
        return z, g, valid

    @classmethod
    def from_arrays(
        cls,
        z: np.ndarray,
        g: np.ndarray,
        valid: np.ndarray | None = None,
        labels: Sequence[str | None] | None = None,
        metadata: Mapping[str, str] | None = None,
    ) -> PartShape:
        """Build from ``z`` (P, dim_z), packed ``g`` (P, 15) and ``valid`` (P,)."""
        z = np.asarray(z)
        g = np.asarray(g)
        if z.ndim != 2 or g.ndim != 2 or g.shape[1] != PACKED_SIZE or len(z) != len(g):
            raise InvalidValueError(f"from_arrays: expected z (P, Z) and g (P, 15), got {z.shape} and {g.shape}")
        n = len(z)
        valid = np.ones(n, dtype=bool) if valid is None else np.asarray(valid, dtype=bool)
        labels = [None] * n if labels is None else list(labels)
        if valid.shape != (n,) or len(labels) != n:
            raise InvalidValueError(f"from_arrays: valid and labels must have {n} entries")
        parts = [Part(z=z[i], g=Gaussian.from_packed(g[i]), valid=bool(valid[i]), label=labels[i]) for i in range(n)]
        return cls(parts=parts, metadata=metadata)


_PADDING_POSE = Gaussian(center=np.zeros(3), radii=np.full(3, 1e-2), rotation=np.eye(3))


def batch_shapes(shapes: Sequence[PartShape]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pad several shapes to the longest one.

    Returns:
        z (B, P, dim_z) float32, g (B, P, 15) float32, valid (B, P) bool.
    """
    if not shapes:
        raise InvalidValueError("batch_shapes: no shapes given")
    dims = {shape.dim_z for shape in shapes}
    if len(dims) != 1:
        raise InvalidValueError(f"batch_shapes: shapes have different latent sizes {sorted(map(str, dims))}")
    max_parts = max(len(shape) for shape in shapes)
    padded = [shape.to_padded(max_parts) for shape in shapes]
    return tuple(np.stack(arrays) for arrays in zip(*padded, strict=True))  # type: ignore[return-value]
