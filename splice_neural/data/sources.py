"""Shape sources for dataset preparation: the real set and the procedural generator.

A :class:`ShapeItem` names one shape (unique ``key``), its category, split and source,
and knows how to load it as a canonical-frame :class:`SegmentedMesh`.
"""

from __future__ import annotations

import csv
import importlib
import importlib.util
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from types import ModuleType
from typing import Any

import attrs

from splice_neural.data.errors import ShapeDataError
from splice_neural.data.segmented_mesh import SegmentedMesh

SPLITS = ("train", "test")
#: ``ShapeItem.source`` of generated shapes; their records' ``source`` adds ``:<category>:<seed>``.
PROCEDURAL_SOURCE = "procedural"


def is_procedural(source: str) -> bool:
    """Whether a manifest entry's or a record's ``source`` names a generated shape."""
    return str(source).startswith(PROCEDURAL_SOURCE)


@attrs.frozen
class ShapeItem:
    """One shape to preprocess.

    Attributes:
        key: unique, path-safe id, e.g. ``"real/chair/psb_101"``; the record is stored
            at ``<out_dir>/records/<key>.npz``.
        category, split (``"train"``/``"test"``), source (``"partnet"``, ``"psb"``,
        ``"procedural"``, ...).
        load: returns the canonical-frame mesh.
    """

    key: str
    category: str
    split: str
    source: str
    load: Callable[[], SegmentedMesh] = attrs.field(eq=False, repr=False)


def real_items(root: str | Path = "/work/shared/data") -> list[ShapeItem]:
    """Every shape of the curated real set, with the train/test split of ``index.csv``.

    Raises:
        ShapeDataError: no/unreadable ``index.csv``, a missing column or an unknown split.
    """
    from splice_neural.data.canonical import load_canonical

    root = Path(root)
    index = root / "index.csv"
    if not index.is_file():
        raise ShapeDataError(f"{index}: file not found (is {root} the real data folder?)")
    try:
        with open(index, newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    except (OSError, csv.Error, UnicodeDecodeError) as exc:
        raise ShapeDataError(f"{index}: unreadable ({exc})") from exc
    items = []
    for line, row in enumerate(rows, start=2):
        try:
            category, split, file, source = (row[k] for k in ("category", "split", "file", "source"))
        except KeyError as exc:
            raise ShapeDataError(f"{index}:{line}: missing column {exc}") from None
        if split not in SPLITS:
            raise ShapeDataError(f"{index}:{line}: unknown split {split!r}")
        path = root / file
        items.append(
            ShapeItem(
                key=f"real/{category}/{Path(file).stem}",
                category=category,
                split=split,
                source=source,
                load=_Loader(load_canonical, (path,)),
            )
        )
    return items


def procedural_items(
    n_per_category: int,
    categories: Sequence[str] | None = None,
    seed: int = 0,
    split: str = "train",
    generator: ModuleType | Any | None = None,
) -> list[ShapeItem]:
    """``n_per_category`` procedural shapes per category (seeds ``seed .. seed + n - 1``).

    Args:
        generator: an object with ``generate(category, seed) -> SegmentedMesh`` and
            ``CATEGORIES``; default: :mod:`splice_neural.data.procedural`.
    Raises:
        ShapeDataError: the generator is not importable, or an unknown category.
    """
    if generator is None:
        try:
            generator = importlib.import_module("splice_neural.data.procedural")
        except ImportError as exc:
            raise ShapeDataError(
                f"procedural generator splice_neural.data.procedural is not importable ({exc})"
            ) from exc
    known = tuple(getattr(generator, "CATEGORIES", ()))
    categories = tuple(categories) if categories is not None else known
    unknown = [c for c in categories if known and c not in known]
    if unknown:
        raise ShapeDataError(f"procedural generator has no categories {unknown} (has {known})")

    source = _picklable(generator)
    return [
        ShapeItem(
            key=f"procedural/{category}/{s:06d}",
            category=category,
            split=split,
            source=PROCEDURAL_SOURCE,
            load=_Loader(_procedural_shape, (source, category, s)),
        )
        for category in categories
        for s in range(seed, seed + n_per_category)
    ]


def _picklable(generator: Any) -> str | Any:
    """What a worker process can rebuild the generator from.

    Modules do not pickle: an importable module travels as its name and is imported in
    the worker; an in-memory module (not importable by name) stays the object, which
    works in this process only (``prepare_dataset(workers=1)``).
    """
    if not isinstance(generator, ModuleType):
        return generator
    name = generator.__name__
    try:
        importable = sys.modules.get(name) is generator or importlib.util.find_spec(name) is not None
    except (ImportError, ValueError):
        importable = False
    return name if importable else generator


def _procedural_shape(generator: str | Any, category: str, seed: int) -> SegmentedMesh:
    """One generated shape in the canonical frame; ``generator`` is a module name or an object."""
    from splice_neural.data.canonical import canonicalize

    if isinstance(generator, str):
        generator = importlib.import_module(generator)
    return canonicalize(generator.generate(category, seed))


@attrs.frozen
class _Loader:
    """A picklable ``functools.partial`` look-alike with a readable repr."""

    fn: Callable[..., SegmentedMesh]
    args: tuple

    def __call__(self) -> SegmentedMesh:
        return self.fn(*self.args)
