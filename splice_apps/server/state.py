"""The editor's state, apart from any user interface.

:class:`EditorState` wraps an :class:`~splice_core.Editor` (shape, history, reference
shapes), a decoder backend, the selected part and a cache of decoded meshes. The HTTP
layer (:mod:`splice_apps.server.app`) only translates requests into its methods, so all
behaviour here is tested in Python without a browser.

Threads: methods may be called from several request threads. Editing state is guarded
by one lock and decoding by another, so a long decode never blocks reading the state
or making the next edit; decoding always works on an immutable shape snapshot.

Two decoders (optional): with a ``preview_backend`` (a faster decoder that reads the
same codes, such as the bundled ``fast`` checkpoint beside ``default``),
:meth:`EditorState.current_mesh` with ``quality="preview"`` answers with the faster
decoder's mesh unless the main one already has the shape, so the page can show an
edit at once and swap in the final mesh when it is ready
(:mod:`~splice_apps.server.decode_tier`).
"""

from __future__ import annotations

import os
import threading
from collections import OrderedDict
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import attrs
import numpy as np

from splice_apps.server.decode_tier import FINAL, MESH_CACHE_SIZE, PREVIEW, QUALITIES, Decoded, DecodeTier
from splice_apps.server.gizmo import gizmo_edit
from splice_apps.server.mix_sources import load_source, source_name, unique_name
from splice_apps.server.slider import is_own_last_edit, reference_part, slider_params
from splice_backends.proxy import BOX_HALF_EXTENT_SIGMAS
from splice_core.backend import DecoderBackend
from splice_core.diffusion_service import DIFFUSION_SERVICE
from splice_core.editor import Editor
from splice_core.errors import InvalidValueError
from splice_core.gaussian import Gaussian
from splice_core.op import lookup_op
from splice_core.params import parse_value
from splice_core.shape import PartShape
from splice_neural.meshing import MeshResult, export_mesh
from splice_neural.meshing.attention import vertex_attention
from splice_neural.meshing.corner_grid import MAX_RESOLUTION
from splice_neural.meshing.export import EXPORTERS
from splice_neural.meshing.palette import part_colors
from splice_ops.copy import CopyOp
from splice_ops.delete import DeleteOp
from splice_ops.interpolate import InterpolateOp
from splice_ops.mix import MixOp
from splice_ops.refine import RefineOp
from splice_ops.vary import VaryOp

#: Meshes whose per-vertex attention is kept (switching the part viewed then costs nothing).
ATTENTION_CACHE_SIZE = 4
#: Default file names for saving when the editor was not opened from a session file.
DEFAULT_SESSION_PATH = Path("splice-editor.session.npz")
DEFAULT_EXPORT_PATH = Path("splice-editor.glb")
#: Space left between a part and its copy (world units).
COPY_GAP = 0.04
#: The reference every session has: its own original shape.
ORIGINAL_REFERENCE = "original"


class EditorState:
    """An editing session as the browser editor sees it.

    Args:
        editor: the editor (shape, history, references, plugins).
        backend: anything with ``field(shape, with_attention=True) -> FieldFn`` (a
            ``splice_backends`` backend, or :class:`~splice_backends.proxy.GaussianBoxBackend`).
        resolution: meshing grid resolution.
        method: ``coarse_to_fine`` or ``dense``.
        session_path: where :meth:`save` writes by default.
        export_path: where :meth:`export` writes by default.
        backend_label: how the backend is described to the user.
        preview_backend: a faster decoder of the same codes, for preview meshes (or None).
        preview_label: how the preview decoder is described to the user.
    """

    def __init__(
        self,
        editor: Editor,
        backend: DecoderBackend,
        *,
        resolution: int = 64,
        method: str = "coarse_to_fine",
        session_path: str | os.PathLike[str] | None = None,
        export_path: str | os.PathLike[str] | None = None,
        backend_label: str | None = None,
        preview_backend: DecoderBackend | None = None,
        preview_label: str | None = None,
    ) -> None:
        if int(resolution) != resolution or not 8 <= resolution <= MAX_RESOLUTION:
            raise InvalidValueError(f"resolution must be an integer from 8 to {MAX_RESOLUTION}, got {resolution!r}")
        self.editor = editor
        self.backend = backend
        self.resolution = int(resolution)
        self.method = method
        self.session_path = Path(session_path) if session_path is not None else DEFAULT_SESSION_PATH
        self.export_path = Path(export_path) if export_path is not None else DEFAULT_EXPORT_PATH
        self.backend_label = backend_label or str(getattr(backend, "name", type(backend).__name__))
        self._selection: int | None = None
        self._version = 0
        #: The version last saved (or opened): an edit, undo or redo since makes the session unsaved.
        self._saved_version = 0
        self._lock = threading.RLock()
        # One lock for both decoders: two decodes at once on the same cores run far
        # slower than one after the other.
        self._decode_lock = threading.Lock()
        self._final = DecodeTier(backend, self.resolution, method, FINAL)
        self._preview = (
            None if preview_backend is None else DecodeTier(preview_backend, self.resolution, method, PREVIEW)
        )
        self.preview_label = preview_label or (
            None if preview_backend is None else str(getattr(preview_backend, "name", type(preview_backend).__name__))
        )
        #: id(Decoded) -> (that Decoded, (V, P) attention at its mesh's vertices)
        self._attention: OrderedDict[int, tuple[Decoded, np.ndarray]] = OrderedDict()
        #: Recent shape versions, so a click on a mesh an edit has replaced still resolves.
        self._shapes_by_version: OrderedDict[int, PartShape] = OrderedDict({0: editor.shape})

    # --- reading ---------------------------------------------------------------------

    @property
    def shape(self) -> PartShape:
        """The current shape."""
        with self._lock:
            return self.editor.shape

    @property
    def selection(self) -> int | None:
        """Index of the selected part, or None."""
        with self._lock:
            return self._selection

    @property
    def version(self) -> int:
        """Counts changes of the current shape (edits, undo, redo); the mesh is tagged with it."""
        with self._lock:
            return self._version

    def snapshot(self) -> dict[str, Any]:
        """Everything the page shows, as JSON data."""
        with self._lock:
            shape = self.editor.shape
            history = self.editor.history
            selection = self._selection
            colors = part_colors(np.arange(len(shape)))
            return {
                "version": self._version,
                "name": shape.metadata.get("name", ""),
                "selection": selection,
                "selection_label": _part_label(shape, selection) if selection is not None else None,
                "parts": [
                    {
                        "index": i,
                        "label": part.label,
                        "valid": bool(part.valid),
                        "center": part.g.center.tolist(),
                        "radii": part.g.radii.tolist(),
                        "quaternion": part.g.quaternion.tolist(),
                        "color": "#{:02x}{:02x}{:02x}".format(*colors[i][:3]),
                    }
                    for i, part in enumerate(shape.parts)
                ],
                "history": {
                    "cursor": history.cursor,
                    "can_undo": history.can_undo,
                    "can_redo": history.can_redo,
                    "entries": [
                        {"step": k + 1, "op": e.op, "params": dict(e.params), "applied": k < history.cursor}
                        for k, e in enumerate(history.entries)
                    ],
                },
                "ops": [
                    {"name": name, "summary": cls.summary, "params": cls.describe()}
                    for name, cls in sorted(self.editor.ops.items())
                ],
                "sources": [
                    {"name": name, "parts": [{"index": i, "label": p.label, "valid": p.valid} for i, p in enumerate(s)]}
                    for name, s in sorted(self.editor.references.items())
                ],
                "backend": self.backend_label,
                "preview": self.preview_label,
                "refine": DIFFUSION_SERVICE in self.editor.services and RefineOp.name in self.editor.ops,
                "vary": DIFFUSION_SERVICE in self.editor.services and VaryOp.name in self.editor.ops,
                "resolution": self.resolution,
                "session_path": str(self.session_path),
                "unsaved": self._version != self._saved_version,
                "export_path": str(self.export_path),
                "last_decode": None
                if self._final.last is None
                else {"seconds": self._final.last.seconds, "faces": self._final.last.n_faces},
            }

    # --- meshes ----------------------------------------------------------------------

    def mesh(self, shape: PartShape | None = None, quality: str = FINAL) -> Decoded:
        """The mesh of ``shape`` (default: the current shape), from a cache when one has it.

        Args:
            quality: ``final`` (the main decoder) or ``preview``: the main decoder's mesh
                if it has the shape already, else the preview decoder's (the main one's
                when there is no preview decoder). The result's ``quality`` says which.
        """
        if quality not in QUALITIES:
            raise InvalidValueError(f"mesh quality must be one of {', '.join(QUALITIES)}, got {quality!r}")
        if shape is None:
            shape = self.shape
        with self._decode_lock:
            if quality == PREVIEW and self._preview is not None and self._final.cached(shape) is None:
                return self._preview.decode(shape)
            return self._final.decode(shape)

    def current_mesh(self, quality: str = FINAL) -> tuple[int, Decoded]:
        """``(version, mesh)`` of the current shape, consistent with each other (see :meth:`mesh`)."""
        while True:
            with self._lock:
                version, shape = self._version, self.editor.shape
            decoded = self.mesh(shape, quality)
            with self._lock:
                if self._version == version:
                    return version, decoded

    def attention(self, part: int) -> tuple[int, np.ndarray]:
        """The decoder's attention to part ``part`` at every vertex of the current mesh.

        Returns:
            ``(version, weights)``: the mesh's shape version and (V,) float32 weights in
            [0, 1], in the vertex order of ``GET /api/mesh`` for that version.
        Raises:
            InvalidValueError: ``part`` is not a valid part, or the backend gives no
                attention.
        """
        version, decoded = self.current_mesh()
        index = decoded.shape.check_index(part)
        if not decoded.shape[index].valid:
            raise InvalidValueError(f"attention: part {index} is deleted")
        if decoded.result is None:
            return version, np.zeros(0, np.float32)
        with self._decode_lock:  # the backend's caches are not shared between threads
            cached = self._attention.get(id(decoded))
            if cached is None or cached[0] is not decoded:
                field = self.backend.field(decoded.shape, with_attention=True)
                cached = (decoded, vertex_attention(field, decoded.result.mesh.vertices))
                self._attention[id(decoded)] = cached
                while len(self._attention) > ATTENTION_CACHE_SIZE:
                    self._attention.popitem(last=False)
            self._attention.move_to_end(id(decoded))
        return version, np.clip(cached[1][:, index], 0.0, 1.0)

    def export_bytes(self, suffix: str = ".glb") -> bytes:
        """The current mesh as a file's bytes (``.glb``, ``.obj`` or ``.ply``)."""
        result = self._mesh_for_export()
        exporter = EXPORTERS.get(suffix)
        if exporter is None:
            raise InvalidValueError(f"unknown mesh format {suffix!r}; use one of {', '.join(sorted(EXPORTERS))}")
        return exporter(result.mesh)

    def _mesh_for_export(self) -> MeshResult:
        decoded = self.mesh()
        if decoded.result is None or decoded.n_faces == 0:
            raise InvalidValueError("nothing to export: the current shape decodes to an empty mesh")
        return decoded.result

    # --- selection -------------------------------------------------------------------

    def select(self, part: int | None) -> int | None:
        """Select part ``part`` (a valid part's index) or clear the selection with None."""
        with self._lock:
            if part is None:
                self._selection = None
                return None
            if isinstance(part, bool) or not isinstance(part, int | np.integer):
                raise InvalidValueError(f"select: expected a part index, got {part!r}")
            shape = self.editor.shape
            index = shape.check_index(int(part))
            if not shape[index].valid:
                raise InvalidValueError(f"select: part {index} is deleted")
            self._selection = index
            return index

    def select_face(self, face: int, version: int | None = None, quality: str = FINAL) -> int | None:
        """Select the part that owns face ``face`` of a drawn mesh (the face the user clicked).

        Part indices never change (a delete only marks a part invalid), so a click on a
        mesh that an edit has since replaced still names the right part, as long as that
        part is still there.

        Args:
            face: index into the faces of the mesh of shape version ``version``.
            version: the :attr:`version` of the mesh the click was on (default: current);
                one of the last :data:`MESH_CACHE_SIZE` versions.
            quality: that mesh's ``quality`` (its faces are a preview's or the final's).
        Returns:
            the selected part index (None when the mesh has no part information).
        """
        with self._lock:
            wanted = self._version if version is None else int(version)
            shape = self._shapes_by_version.get(wanted)
        if shape is None:
            raise InvalidValueError(f"select: mesh version {version} is unknown or too old; click again")
        if quality not in QUALITIES:
            raise InvalidValueError(f"select: mesh quality must be one of {', '.join(QUALITIES)}, got {quality!r}")
        # The faces of exactly the mesh clicked: a preview's even when the final one has
        # arrived since.
        tier = self._preview if quality == PREVIEW and self._preview is not None else self._final
        with self._decode_lock:
            decoded = tier.decode(shape)
        face_part = None if decoded.result is None else decoded.result.face_part
        if face_part is None:
            return self.select(None)
        if isinstance(face, bool) or not isinstance(face, int | np.integer) or not 0 <= face < len(face_part):
            raise InvalidValueError(f"select: face {face!r} is not in that mesh (0..{len(face_part) - 1})")
        return self.select(int(face_part[face]))

    # --- editing ---------------------------------------------------------------------

    def apply(self, op: str, params: Mapping[str, Any] | None = None, raw: bool = False) -> PartShape:
        """Apply op ``op`` as one history entry.

        Args:
            op: a registered op name.
            params: its parameters; an op with a ``parts`` parameter that is not given
                edits the selected part.
            raw: values are text as typed on the command line (``0,0.1,0``, ``leg``);
                they are parsed like ``splice edit -p``, and empty ones are left out.
        """
        values = dict(params or {})
        if raw:
            values = {k: parse_value(str(v)) for k, v in values.items() if str(v).strip() != ""}
        with self._lock:
            op_class = lookup_op(self.editor.ops, op)
            wants_parts = any(f.name == "parts" for f in attrs.fields(op_class))
            if wants_parts and "parts" not in values:
                if self._selection is None:
                    raise InvalidValueError(f"{op}: select a part first (or give 'parts')")
                values["parts"] = [self._selection]
            before = len(self.editor.shape)
            shape = self.editor.apply(op, **values)
            self._new_version()
            if len(shape) > before:  # copy or mix appended parts: select the first new one
                self._selection = before
            else:
                self._keep_valid_selection()
            return shape

    def transform(self, mode: str, part: int, delta: Mapping[str, Any]) -> bool:
        """Apply one finished gizmo drag (see :mod:`splice_apps.server.gizmo`) as one history entry.

        Returns:
            True when an edit was recorded, False when the drag changed nothing.
        """
        edit = gizmo_edit(mode, part, delta)
        if edit is None:
            return False
        self.apply(edit[0], edit[1])
        return True

    def copy(self, offset: tuple[float, float, float] | None = None) -> PartShape:
        """Copy the selected part; the copy becomes the selection.

        Args:
            offset: where the copy goes, relative; default: beside the original along +x
                (its box's width plus a small gap), so the two do not overlap.
        """
        if offset is None:
            with self._lock:
                if self._selection is None:
                    raise InvalidValueError("copy: select a part first")
                offset = (box_width_x(self.editor.shape[self._selection].g) + COPY_GAP, 0.0, 0.0)
        return self.apply(CopyOp.name, {"offset": [float(v) for v in offset]})

    def delete(self) -> PartShape:
        """Delete the selected part."""
        return self.apply(DeleteOp.name)

    def mix(self, source: str, take: Any, replace_selected: bool = False, fit: str = "auto") -> PartShape:
        """Take parts ``take`` from reference shape ``source``; replace the selected part or append."""
        params: dict[str, Any] = {"source": source, "take": take, "fit": fit}
        if replace_selected:
            with self._lock:
                if self._selection is None:
                    raise InvalidValueError("mix: select the part to replace first")
                params["replace"] = [self._selection]
        return self.apply(MixOp.name, params)

    def interpolate(
        self, source: str, t: float, pose: bool = False, towards: int | None = None, replace: bool = False
    ) -> PartShape:
        """Interpolate the selected part a fraction ``t`` towards a part of reference ``source``.

        One slider release (see :mod:`splice_apps.server.slider`).

        Args:
            towards: index of the reference part; default: the part with the selected
                part's label (:func:`~splice_apps.server.slider.reference_part`).
            pose: also interpolate the pose.
            replace: when the last applied edit is this slider's own (same part, source,
                reference part and pose), replace it instead of adding one, so each
                slider session is one history entry.
        """
        with self._lock:
            if self._selection is None:
                raise InvalidValueError("interpolate: select a part first")
            part = self._selection
            reference = self.editor.references.get(source)
            if reference is None:
                names = ", ".join(sorted(self.editor.references)) or "none loaded"
                raise InvalidValueError(f"interpolate: no source {source!r} (sources: {names})")
            if towards is None:
                towards = reference_part(self.editor.shape, part, reference, source)
            params = slider_params(source, part, towards, t, pose)
            undone = replace and is_own_last_edit(self.editor.history, params)
            if undone:
                self.editor.undo()
            try:
                return self.apply(InterpolateOp.name, params)
            except Exception:
                if undone:  # a refused release leaves the previous one in place
                    self.editor.redo()
                raise

    def add_source(self, spec: str, name: str | None = None) -> str:
        """Make a shape available to ``mix``: ``sample:NAME`` or a shape/session file path.

        Returns:
            the name it is available under (made unique).
        """
        suggested, shape = load_source(spec)
        with self._lock:
            chosen = name or unique_name(suggested, self.editor.references)
            self.editor.add_reference(chosen, shape)
            return chosen

    def undo(self) -> PartShape:
        """Undo the last applied edit."""
        with self._lock:
            shape = self.editor.undo()
            self._changed()
            return shape

    def redo(self) -> PartShape:
        """Redo the next undone edit."""
        with self._lock:
            shape = self.editor.redo()
            self._changed()
            return shape

    def goto(self, cursor: int) -> PartShape:
        """Undo or redo until ``cursor`` edits are applied."""
        with self._lock:
            history = self.editor.history
            if isinstance(cursor, bool) or not isinstance(cursor, int) or not 0 <= cursor <= len(history.entries):
                raise InvalidValueError(f"goto: cursor must be in 0..{len(history.entries)}, got {cursor!r}")
            if cursor == history.cursor:
                return self.editor.shape
            while history.cursor > cursor:
                self.editor.undo()
            while history.cursor < cursor:
                self.editor.redo()
            self._changed()
            return self.editor.shape

    # --- files -----------------------------------------------------------------------

    def save(self, path: str | os.PathLike[str] | None = None) -> Path:
        """Save the session (original shape and every edit) atomically; default :attr:`session_path`."""
        with self._lock:
            target = Path(path) if path else self.session_path
            written = self.editor.save(target)
            self.session_path = target
            self._saved_version = self._version
            return written

    def open_session(
        self, shape: PartShape, session_path: str | os.PathLike[str], export_path: str | os.PathLike[str]
    ) -> Path:
        """Replace the session by a new one that starts from ``shape`` (an imported mesh),
        and save it at ``session_path`` at once.

        The new session has its own history and the same plugins, services and mix
        sources; its ``original`` reference is ``shape``, and the shape the old session
        was showing stays available as a mix source, named after the old session file.
        The old session's unsaved edits are not written anywhere. When the save fails,
        the old session stays as it was.

        Returns:
            the session file written.
        """
        with self._lock:
            previous = self.editor
            editor = Editor(
                shape,
                registry=previous.registry,
                max_history=previous.history.max_length,
                services=previous.services,
            )
            for name, reference in previous.references.items():
                if name != ORIGINAL_REFERENCE:
                    editor.add_reference(name, reference)
            editor.add_reference(ORIGINAL_REFERENCE, shape)
            editor.add_reference(unique_name(source_name(str(self.session_path)), editor.references), previous.shape)
            written = editor.save(session_path)
            self.editor = editor
            self.session_path = Path(session_path)
            self.export_path = Path(export_path)
            self._selection = None
            # A click on a mesh of the old session must not select a part of the new one,
            # and the old mesh is no starting point for decoding an unrelated shape.
            self._shapes_by_version.clear()
            for tier in self._tiers():
                tier.forget()
            self._new_version()
            self._saved_version = self._version
            return written

    def export(self, path: str | os.PathLike[str] | None = None) -> Path:
        """Write the current mesh (``.glb``, ``.obj`` or ``.ply``); default :attr:`export_path`."""
        target = Path(path) if path else self.export_path
        written = export_mesh(self._mesh_for_export().mesh, target)
        with self._lock:
            self.export_path = target
        return written

    # --- internals -------------------------------------------------------------------

    def _tiers(self) -> list[DecodeTier]:
        return [self._final] if self._preview is None else [self._final, self._preview]

    def _changed(self) -> None:
        self._new_version()
        self._keep_valid_selection()

    def _new_version(self) -> None:
        self._version += 1
        self._shapes_by_version[self._version] = self.editor.shape
        while len(self._shapes_by_version) > MESH_CACHE_SIZE:
            self._shapes_by_version.popitem(last=False)

    def _keep_valid_selection(self) -> None:
        shape = self.editor.shape
        if self._selection is not None and (self._selection >= len(shape) or not shape[self._selection].valid):
            self._selection = None


def box_width_x(g: Gaussian) -> float:
    """World-x width of a part's box (half-extents ``sqrt(3) * radii`` along its axes)."""
    return float(2.0 * BOX_HALF_EXTENT_SIGMAS * np.abs(g.rotation[0]) @ g.radii)


def _part_label(shape: PartShape, index: int) -> str:
    label = shape[index].label
    return f"{label} #{index}" if label else f"part #{index}"
