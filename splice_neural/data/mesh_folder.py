"""A folder of the user's own segmented meshes as shapes to prepare (``data prepare --meshes``).

Every ``.glb``, ``.gltf`` and ``.obj`` file under the folder is one shape, read exactly
as ``splice import`` reads it (:func:`~.import_mesh.load_import_mesh`: parts from OBJ
groups/objects and GLB nodes, labels normalised from names, optional re-segmentation,
the canonical frame). Files directly in the folder take the category given by the
caller; files in a subfolder take the subfolder's name (``DIR/chair/a.obj`` is a
chair) unless a category is given, which then applies to all.

The test split is either an explicit list of file stems or a seeded fraction: in each
category the ``round(fraction * n)`` files (at least one when the category has two or
more files and the fraction is positive) with the lowest seeded hash of their key go to
test. A file's hash depends only on its own key and the seed, so the split does not
depend on listing order; adding files to the folder can move a few between splits
(prepare into a new ``--out`` then, or pin the split with a list).
"""

from __future__ import annotations

import zlib
from collections import defaultdict
from collections.abc import Iterable
from pathlib import Path

import attrs

from splice_neural.data.errors import ShapeDataError
from splice_neural.data.segmented_mesh import SegmentedMesh
from splice_neural.data.sources import ShapeItem

#: File types a mesh folder may hold (what :func:`~.load_any.load_segmented` reads as parts).
MESH_SUFFIXES = (".glb", ".gltf", ".obj")
#: ``ShapeItem.source`` of shapes from a user's mesh folder.
MESH_FOLDER_SOURCE = "meshes"
#: Default share of each category that goes to the test split.
DEFAULT_TEST_FRACTION = 0.2


@attrs.frozen
class MeshFile:
    """One mesh file found in the folder.

    Attributes:
        path: the file.
        stem: its name without the suffix (``a`` for ``chair/a.obj``).
        relative: its path under the folder without the suffix (``chair/a``).
        category: from the caller or the subfolder.
    """

    path: Path
    stem: str
    relative: str
    category: str

    @property
    def key(self) -> str:
        """The record key, ``meshes/<category>/<relative>``."""
        # a file in its category's own subfolder does not repeat the category
        name = self.relative.removeprefix(f"{self.category}/")
        return f"{MESH_FOLDER_SOURCE}/{self.category}/{name}"


def find_mesh_files(root: str | Path, category: str | None = None) -> list[MeshFile]:
    """Every mesh file under ``root`` (sorted by path), with its category.

    Raises:
        ShapeDataError: ``root`` is not a folder, holds no mesh files, has files at its
            top level but no ``category``, or two files would share a key.
    """
    root = Path(root)
    if not root.is_dir():
        raise ShapeDataError(f"{root}: not a folder (--meshes takes a folder of .glb/.gltf/.obj files)")
    paths = sorted(p for p in root.rglob("*") if p.is_file() and p.suffix.lower() in MESH_SUFFIXES)
    if not paths:
        raise ShapeDataError(f"{root}: no {'/'.join(MESH_SUFFIXES)} files in this folder or its subfolders")
    found = []
    for path in paths:
        relative = path.relative_to(root).with_suffix("").as_posix()
        folders = relative.split("/")[:-1]
        chosen = category or (folders[0] if folders else None)
        if not chosen:
            raise ShapeDataError(
                f"{path}: a file at the top of {root} has no category; pass --category NAME "
                "or put the files in subfolders named by category (chair/, table/)"
            )
        found.append(MeshFile(path=path, stem=path.stem, relative=relative, category=_safe_category(chosen)))
    _check_unique_keys(found)
    return found


def _safe_category(name: str) -> str:
    name = name.strip()
    if not name or "/" in name or "\\" in name or name in (".", ".."):
        raise ShapeDataError(f"category {name!r}: give a plain name such as 'chair'")
    return name


def _check_unique_keys(files: list[MeshFile]) -> None:
    by_key: dict[str, MeshFile] = {}
    for file in files:
        other = by_key.setdefault(file.key, file)
        if other is not file:
            raise ShapeDataError(
                f"{other.path} and {file.path} would be the same shape {file.key!r}; rename one of them"
            )


def read_test_list(path: str | Path) -> list[str]:
    """The entries of a test-list file: one file stem (``a``) or relative path (``chair/a``)
    per line; blank lines and ``#`` comments are skipped.

    Raises:
        ShapeDataError: the file cannot be read.
    """
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise ShapeDataError(f"{path}: unreadable test list ({exc})") from exc
    entries = [line.split("#", 1)[0].strip() for line in lines]
    return [
        Path(entry).with_suffix("").as_posix() if Path(entry).suffix.lower() in MESH_SUFFIXES else entry
        for entry in entries
        if entry
    ]


def split_by_list(files: list[MeshFile], test: Iterable[str]) -> dict[str, str]:
    """``relative path -> split``: a file is test when the list names its stem or relative path.

    Raises:
        ShapeDataError: an entry names no file (a typo would silently train on a test shape).
    """
    wanted = set(test)
    unknown = sorted(wanted - {f.stem for f in files} - {f.relative for f in files})
    if unknown:
        raise ShapeDataError(f"test list names files that are not in the folder: {', '.join(unknown[:10])}")
    return {f.relative: "test" if f.stem in wanted or f.relative in wanted else "train" for f in files}


def split_by_fraction(files: list[MeshFile], fraction: float, seed: int = 0) -> dict[str, str]:
    """``relative path -> split`` with ``fraction`` of each category in test (see the module doc).

    Raises:
        ShapeDataError: ``fraction`` outside [0, 1).
    """
    if not 0.0 <= fraction < 1.0:
        raise ShapeDataError(f"test fraction must be in [0, 1), got {fraction!r}")
    by_category: dict[str, list[MeshFile]] = defaultdict(list)
    for file in files:
        by_category[file.category].append(file)
    splits = {}
    for members in by_category.values():
        n_test = int(round(fraction * len(members)))
        if fraction > 0 and len(members) >= 2:
            n_test = min(max(n_test, 1), len(members) - 1)
        ranked = sorted(members, key=lambda f: (zlib.crc32(f"{seed}:{f.key}".encode()), f.key))
        for rank, file in enumerate(ranked):
            splits[file.relative] = "test" if rank < n_test else "train"
    return splits


def mesh_folder_items(
    root: str | Path,
    *,
    category: str | None = None,
    test_fraction: float = DEFAULT_TEST_FRACTION,
    test_list: Iterable[str] | None = None,
    seed: int = 0,
    segment: str | None = None,
    split_components: bool = False,
    min_piece_fraction: float | None = None,
) -> list[ShapeItem]:
    """One :class:`ShapeItem` per mesh file under ``root``.

    Args:
        category: every file's category (default: its subfolder's name).
        test_fraction, seed: the seeded split, used when ``test_list`` is None.
        test_list: stems or relative paths of the test files; every other file trains.
        segment, split_components, min_piece_fraction: as for ``splice import``
            (:func:`~.import_mesh.load_import_mesh`).
    Raises:
        ShapeDataError: see :func:`find_mesh_files`, :func:`split_by_list`,
            :func:`split_by_fraction`. Files that fail to load are reported by
            :func:`~.prepare.prepare_dataset` under ``failed``.
    """
    files = find_mesh_files(root, category)
    splits = split_by_list(files, test_list) if test_list is not None else split_by_fraction(files, test_fraction, seed)
    options = {"segment": segment, "split": bool(split_components)}
    if min_piece_fraction is not None:
        options["min_piece_fraction"] = float(min_piece_fraction)
    return [
        ShapeItem(
            key=file.key,
            category=file.category,
            split=splits[file.relative],
            source=MESH_FOLDER_SOURCE,
            load=_MeshLoader(file.path, file.category, tuple(sorted(options.items()))),
        )
        for file in files
    ]


@attrs.frozen
class _MeshLoader:
    """Loads one file for a worker process (picklable: a path and plain options)."""

    path: Path
    category: str
    options: tuple[tuple[str, object], ...]

    def __call__(self) -> SegmentedMesh:
        from splice_neural.data.import_mesh import load_import_mesh

        mesh = load_import_mesh(self.path, **dict(self.options))
        return attrs.evolve(mesh, category=self.category)
