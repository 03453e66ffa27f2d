"""Part labels from the names modelling tools give objects, groups and nodes.

Tools number their copies: ``leg_4`` (glTF exporters, trimesh), ``Leg.001`` (Blender),
``leg 3``, ``LEG-2``, ``leg4``. Selection by label wants one ``leg`` for all of them,
so :func:`normalize_label`:

1. strips trailing copy numbers together with the separator before them (``_``, ``-``,
   ``.``, space), repeatedly, so ``Leg_2.001`` loses both;
2. lower-cases, and joins the words that remain with ``_`` (``Back Rest`` and
   ``back-rest`` both become ``back_rest``);
3. falls back to :data:`FALLBACK_LABEL` when nothing is left (``001``, ``_``, ``""``).

Digits inside a name stay (``leg_4_left`` -> ``leg_4_left``); trailing digits always go,
so a name that ends in a meaningful number (``mp3``) loses it. The raw name is kept
beside the label (``SegmentedMesh.part_names``, ``Part.name``).
"""

from __future__ import annotations

import re

#: Label of a part whose name is nothing but numbers and separators.
FALLBACK_LABEL = "part"

_TRAILING_NUMBER = re.compile(r"[\s._\-]*\d+$")
_SEPARATORS = re.compile(r"[\s._\-]+")


def normalize_label(name: str) -> str:
    """The selection label for a part named ``name`` (see the module docstring)."""
    text = str(name).strip()
    while True:
        stripped = _TRAILING_NUMBER.sub("", text).rstrip(" \t._-")
        if stripped == text:
            break
        text = stripped
    words = _SEPARATORS.sub("_", text.lower()).strip("_")
    return words or FALLBACK_LABEL
