"""``RecordDataset``: a torch map-style dataset over a folder from ``prepare_dataset``."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

from torch.utils.data import Dataset

from splice_neural.data.prepare import read_manifest
from splice_neural.data.record import TrainingRecord, load_record


class RecordDataset(Dataset):
    """Torch-style map dataset over a prepared folder; ``ds[i]`` is a TrainingRecord.

    Args:
        out_dir: folder written by :func:`prepare_dataset`.
        split: ``"train"``, ``"test"`` or None (all).
        categories, sources: optional filters.
        cache: keep loaded records in memory (per dataset object).

    Use ``torch.utils.data.DataLoader(ds, collate_fn=list, ...)``: records differ in
    part count, so batches are lists.
    """

    def __init__(
        self,
        out_dir: str | Path,
        split: str | None = None,
        categories: Iterable[str] | None = None,
        sources: Iterable[str] | None = None,
        cache: bool = False,
    ) -> None:
        self.root = Path(out_dir)
        manifest = read_manifest(self.root)
        cats = None if categories is None else set(categories)
        srcs = None if sources is None else set(sources)
        self.entries: list[dict[str, Any]] = [
            e
            for e in manifest["shapes"]
            if (split is None or e["split"] == split)
            and (cats is None or e["category"] in cats)
            and (srcs is None or e["source"] in srcs)
        ]
        self.config: dict[str, Any] = manifest["config"]
        self._cache: dict[int, TrainingRecord] | None = {} if cache else None

    def __len__(self) -> int:
        return len(self.entries)

    def __getitem__(self, index: int) -> TrainingRecord:
        if self._cache is not None and index in self._cache:
            return self._cache[index]
        record = load_record(self.root / self.entries[index]["file"])
        if self._cache is not None:
            self._cache[index] = record
        return record
