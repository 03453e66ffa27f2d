"""The editor's import: an uploaded mesh file in, a fitted shape out, as ``splice import`` does it.

The bytes are written to a private temporary folder under the request's safe stem
(:func:`~.import_request.safe_stem`; the readers pick the format from the suffix and an
OBJ names its unnamed faces after the file), read with
:func:`~splice_neural.data.import_mesh.load_import_mesh` (the file's parts, or
``--segment components`` / ``--split-components``), encoded and fitted by
:func:`~splice_neural.encoding.encode_imported` with the request's budget, and the
folder is removed. The shape's metadata names the uploaded file, never the temporary
path, and records the fit (``fit_steps``, ``fit_seconds``, ...).

One import runs at a time (:meth:`MeshImporter.exclusive`): fitting takes the CPU for
its whole budget, a second would only slow the first down, and the caller that opens
the result as a session holds the same slot, so two imports cannot pick the same new
file name. The network is asked for when the first import needs
it, so serving with ``--backend proxy`` starts without loading it.
"""

from __future__ import annotations

import contextlib
import tempfile
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import attrs

from splice_apps.server.errors import ImportBusyError, ImportUnavailableError, PayloadTooLargeError
from splice_apps.server.import_request import IMPORT_SUFFIXES, MAX_FIT_SECONDS, ImportRequest
from splice_apps.server.limits import IMPORT_BODY_BYTES, describe_bytes
from splice_core.errors import InvalidValueError, ShapeDataError
from splice_core.shape import PartShape
from splice_neural.fit_budget import DEFAULT_FIT_SECONDS
from splice_neural.fit_verdict import fit_verdict


@attrs.frozen
class ImportedShape:
    """The result of an import.

    Attributes:
        shape: the encoded (and, when asked, fitted) shape.
        request: what was asked for.
        note: advice for the user (a file with one part), or None.
    """

    shape: PartShape
    request: ImportRequest
    note: str | None = None

    def summary(self) -> dict[str, Any]:
        """What the page shows about the import, as JSON data."""
        meta = self.shape.metadata
        fit = None
        if "fit_steps" in meta:
            fit = {
                "steps": int(meta["fit_steps"]),
                "seconds": float(meta["fit_seconds"]),
                # of those, judging the fit by its meshes after the budget
                "judge_seconds": float(meta.get("fit_judge_seconds", 0.0)),
                "initial_loss": float(meta["fit_initial_loss"]),
                "final_loss": float(meta["fit_final_loss"]),
                "stopped": str(meta["fit_stopped"]),
                # "fitted", "partly" (some parts' fitted codes) or "encoder" (none
                # came closer); absent from shapes fitted before the fit judged itself
                "kept": meta.get("fit_kept"),
                "verdict": fit_verdict(meta),
            }
        return {"file": self.request.file_name, "parts": len(self.shape), "fit": fit, "note": self.note}


class MeshImporter:
    """Encodes uploaded meshes with one network.

    Args:
        load_model: returns the :class:`~splice_neural.model.network.SpliceModel` to
            encode and fit with (called once, at the first import); it should be the
            network the editor decodes with, so imported codes mean what they say.
            :class:`~splice_core.errors.InvalidValueError` from it (no checkpoint) makes
            imports answer 409.
        fit_seconds: the default fitting budget (that of ``splice import``).
        max_bytes: the largest file accepted.
    """

    def __init__(
        self,
        load_model: Callable[[], Any],
        *,
        fit_seconds: float = DEFAULT_FIT_SECONDS,
        max_bytes: int = IMPORT_BODY_BYTES,
    ) -> None:
        self._load_model = load_model
        self._model: Any = None
        self.fit_seconds = float(fit_seconds)
        self.max_bytes = int(max_bytes)
        # Re-entrant: encode() takes the slot itself, also inside a caller's exclusive().
        self._busy = threading.RLock()

    def describe(self) -> dict[str, Any]:
        """The import's settings, for the page."""
        return {
            "available": True,
            "suffixes": list(IMPORT_SUFFIXES),
            "max_bytes": self.max_bytes,
            "fit_seconds": self.fit_seconds,
            "max_fit_seconds": MAX_FIT_SECONDS,
        }

    @contextlib.contextmanager
    def exclusive(self) -> Iterator[None]:
        """Hold the one import slot for the ``with`` block.

        Raises:
            ImportBusyError: another thread holds it.
        """
        if not self._busy.acquire(blocking=False):
            raise ImportBusyError("another import is in progress; wait for it to finish")
        try:
            yield
        finally:
            self._busy.release()

    def encode(self, data: bytes, request: ImportRequest) -> ImportedShape:
        """Read, encode and fit the uploaded file ``data`` as ``request`` says.

        Raises:
            ImportBusyError: another import is running.
            PayloadTooLargeError: ``data`` is over :attr:`max_bytes`.
            ShapeDataError: the file is not a mesh this reader takes (the message names
                the uploaded file).
            InvalidValueError: an empty file.
            ImportUnavailableError: there is no network to encode with.
        """
        if len(data) > self.max_bytes:
            raise PayloadTooLargeError(
                f"import: {request.file_name!r} is {describe_bytes(len(data))}, over the limit of "
                f"{describe_bytes(self.max_bytes)}"
            )
        if not data.strip():
            raise InvalidValueError(f"import: {request.file_name!r} is empty")
        with self.exclusive(), tempfile.TemporaryDirectory(prefix="splice-import-") as folder:
            model = self._network()
            path = Path(folder) / f"{request.stem}{request.suffix}"
            path.write_bytes(data)
            try:
                return self._encode(model, path, request)
            except ShapeDataError as error:
                # The reader names the file it read: the temporary copy, not the user's.
                raise ShapeDataError(str(error).replace(str(path), request.file_name)) from None

    def _network(self) -> Any:
        if self._model is None:
            try:
                self._model = self._load_model()
            except InvalidValueError as error:
                raise ImportUnavailableError(f"import needs a network to encode with: {error}") from error
        return self._model

    def _encode(self, model: Any, path: Path, request: ImportRequest) -> ImportedShape:
        from splice_neural.data.import_mesh import load_import_mesh
        from splice_neural.encoding import encode_imported
        from splice_neural.fitting import FitConfig

        mesh = load_import_mesh(path, segment=request.segment, split=request.split)
        fit = None if request.fit_seconds is None else FitConfig(seconds=request.fit_seconds)
        shape = encode_imported(model, mesh, path, fit=fit).with_metadata(source=request.file_name)
        note = None
        if mesh.n_parts == 1 and request.segment is None and not request.split:
            note = (
                f"{request.file_name} has only one part; to import its connected components as parts, "
                "tick 'parts = connected components' and import it again"
            )
        return ImportedShape(shape=shape, request=request, note=note)
