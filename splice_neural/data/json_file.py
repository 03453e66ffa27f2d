"""Reading a JSON file of the data layer, with errors that name the file."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from splice_neural.data.errors import ShapeDataError


def read_json(path: str | Path) -> Any:
    """The parsed contents of ``path``.

    Raises:
        ShapeDataError: the file is not UTF-8 JSON, or cannot be read. (Callers check
            existence themselves, with a message saying what the file should be.)
    """
    path = Path(path)
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ShapeDataError(f"{path}: unreadable JSON ({exc})") from exc
    except OSError as exc:
        raise ShapeDataError(f"{path}: cannot read file ({exc})") from exc
