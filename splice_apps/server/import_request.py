"""What ``POST /api/import`` asks for: the uploaded file's name and the import options.

The body is the file itself (``application/octet-stream``); the rest travels in the
query string, as ``splice import`` takes it on its command line::

    POST /api/import?name=chair.obj&segment=components&split=1&fit=20

=========  ==============================================================================
name       the file's name as the user's disk has it (required); its suffix picks the
           reader (:data:`IMPORT_SUFFIXES`), its stem names the shape and the new session
segment    ``components``: make every connected component a part (``--segment``);
           empty or absent: the file's own parts
split      ``1``/``0`` (also ``true``/``false``): split every part into its connected
           components (``--split-components``)
fit        seconds of fitting, in (0, :data:`MAX_FIT_SECONDS`]; ``0`` skips it
           (``--no-fit``); absent: the default budget of ``splice import``
=========  ==============================================================================

Nothing here touches a file: the name is reduced to a safe stem (letters, digits,
``._-``) before anything is written under it.
"""

from __future__ import annotations

import math
import re
from pathlib import PurePosixPath
from urllib.parse import parse_qs

import attrs

from splice_apps.server.errors import BadRequest
from splice_neural.data.import_mesh import SEGMENT_METHODS

#: Formats the editor takes as uploads. A ``.gltf`` is left out because its buffers and
#: textures are usually separate files; its binary form ``.glb`` is one file.
IMPORT_SUFFIXES = (".glb", ".obj", ".ply")
#: Longest fitting budget a request may ask for (seconds), so that one request cannot
#: hold the server's CPU for long.
MAX_FIT_SECONDS = 120.0
#: Longest stem kept from an uploaded file's name.
MAX_STEM_CHARS = 64
#: The query's fields.
FIELDS = ("name", "segment", "split", "fit")

_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")
_TRUE = frozenset({"1", "true", "yes", "on"})
_FALSE = frozenset({"", "0", "false", "no", "off"})


@attrs.frozen
class ImportRequest:
    """A parsed import request.

    Attributes:
        file_name: the uploaded file's base name, as given.
        stem: a file-name-safe stem of it (never empty).
        suffix: its lower-case suffix, one of :data:`IMPORT_SUFFIXES`.
        segment: ``"components"`` or None (the file's own parts).
        split: split every part into its connected components.
        fit_seconds: the fitting budget, or None for no fitting.
    """

    file_name: str
    stem: str
    suffix: str
    segment: str | None = None
    split: bool = False
    fit_seconds: float | None = None


def safe_stem(name: str) -> str:
    """A stem for files named after ``name`` (a base name without its suffix).

    Runs of anything but ASCII letters, digits, ``.``, ``_`` and ``-`` become ``_``;
    leading dots go (no hidden files); at most :data:`MAX_STEM_CHARS` characters;
    ``imported`` when nothing is left.
    """
    stem = _UNSAFE.sub("_", name).lstrip(".")[:MAX_STEM_CHARS].strip("_")
    return stem or "imported"


def parse_import_query(query: str, default_fit_seconds: float | None) -> ImportRequest:
    """The :class:`ImportRequest` in a query string (see the module docstring).

    Args:
        query: the raw query string (without ``?``).
        default_fit_seconds: the budget when ``fit`` is absent (None: no fitting).
    Raises:
        BadRequest: an unknown or repeated field, no name, a suffix the editor does not
            import, or a value out of range.
    """
    try:
        values = parse_qs(query, keep_blank_values=True, strict_parsing=False, max_num_fields=len(FIELDS) + 1)
    except ValueError as error:  # more fields than max_num_fields
        raise BadRequest(f"import: too many query fields (known: {', '.join(FIELDS)})") from error
    unknown = sorted(set(values) - set(FIELDS))
    if unknown:
        raise BadRequest(f"import: unknown option {unknown[0]!r} (known: {', '.join(FIELDS)})"[:200])
    repeated = sorted(key for key, items in values.items() if len(items) > 1)
    if repeated:
        raise BadRequest(f"import: option {repeated[0]!r} given more than once")
    single = {key: items[0].strip() for key, items in values.items()}
    file_name, stem, suffix = _file_name(single.get("name", ""))
    return ImportRequest(
        file_name=file_name,
        stem=stem,
        suffix=suffix,
        segment=_segment(single.get("segment", "")),
        split=_flag(single.get("split", ""), "split"),
        fit_seconds=_fit(single.get("fit"), default_fit_seconds),
    )


def _file_name(given: str) -> tuple[str, str, str]:
    # A browser sends a base name; anything with folders (either slash) keeps its last part.
    name = PurePosixPath(given.replace("\\", "/")).name
    if not name:
        raise BadRequest("import: give the file's name ('name', e.g. name=chair.obj)")
    path = PurePosixPath(name)
    suffix = path.suffix.lower()
    if suffix == ".gltf":
        raise BadRequest(f"import: {name!r}: a .gltf keeps its data in separate files; export a .glb instead"[:200])
    if suffix not in IMPORT_SUFFIXES:
        raise BadRequest(f"import: {name!r} is not one of {', '.join(IMPORT_SUFFIXES)}"[:200])
    return name[:200], safe_stem(path.stem), suffix


def _segment(value: str) -> str | None:
    if value == "":
        return None
    if value not in SEGMENT_METHODS:
        raise BadRequest(f"import: segment must be one of {list(SEGMENT_METHODS)} or empty, got {value!r}"[:200])
    return value


def _flag(value: str, name: str) -> bool:
    lowered = value.lower()
    if lowered in _TRUE:
        return True
    if lowered in _FALSE:
        return False
    raise BadRequest(f"import: {name} must be 1 or 0, got {value!r}"[:200])


def _fit(value: str | None, default: float | None) -> float | None:
    if value is None or value == "":
        return default
    try:
        seconds = float(value)
    except ValueError:
        raise BadRequest(f"import: fit must be a number of seconds (0: no fitting), got {value!r}"[:200]) from None
    if seconds == 0:
        return None
    if not (math.isfinite(seconds) and 0 < seconds <= MAX_FIT_SECONDS):
        raise BadRequest(f"import: fit must be 0 (no fitting) or in (0, {MAX_FIT_SECONDS:g}] seconds, got {value!r}")
    return seconds
