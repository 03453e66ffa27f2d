"""What an error raised while answering a request means in HTTP: its status and JSON body.

Every error a client can cause is a :class:`~splice_core.SpliceError` (or a file error)
and becomes a 4xx; only an unexpected failure (a bug) becomes a 500. The statuses:

* 400 bad input: malformed or mistyped fields, unknown ops or labels, out-of-range
  indices, unreadable files, values an op refuses;
* 403 a path outside the workspace (:class:`~splice_apps.server.workspace.OutsideWorkspaceError`)
  or a file the server may not read;
* 404 a file that is not there;
* 409 the request is fine but the session cannot do it now: nothing to undo or redo,
  an edit a plugin vetoed, an op whose service (the diffusion model) is missing, a
  save or export that would overwrite a file of another kind, an import while another
  runs or without a network to encode with;
* 413 an uploaded file over the import limit.
"""

from __future__ import annotations

from typing import Any

from splice_core.errors import (
    HistoryError,
    MissingDependencyError,
    MissingServiceError,
    OpVetoedError,
    SpliceError,
)


class BadRequest(SpliceError):
    """The request itself is malformed (not JSON, missing or mistyped fields)."""


class OutsideWorkspaceError(SpliceError):
    """A path resolves outside the workspace the editor may read and write."""


class RefusedOverwriteError(SpliceError):
    """A save or export would replace a file that is not a SPLICE file of the same kind."""


class PayloadTooLargeError(SpliceError):
    """An uploaded file is over the size the server accepts."""


class ImportBusyError(SpliceError):
    """An import was asked for while another is still running."""


class ImportUnavailableError(SpliceError):
    """The editor has no network to encode an imported mesh with."""


#: Checked in order; the first class the error is an instance of gives the status.
STATUS_BY_ERROR: tuple[tuple[type[BaseException], int], ...] = (
    (OutsideWorkspaceError, 403),
    (PayloadTooLargeError, 413),
    (RefusedOverwriteError, 409),
    (ImportBusyError, 409),
    (ImportUnavailableError, 409),
    (HistoryError, 409),
    (OpVetoedError, 409),
    (MissingServiceError, 409),
    (MissingDependencyError, 409),
    (SpliceError, 400),
    (FileNotFoundError, 404),
    (PermissionError, 403),
    (OSError, 400),
    (ValueError, 400),
)


def status_for(error: BaseException) -> int:
    """The HTTP status for ``error``: a 4xx for anything a client can cause, else 500."""
    for kind, status in STATUS_BY_ERROR:
        if isinstance(error, kind):
            return status
    return 500


def error_body(error: BaseException | str, kind: str | None = None) -> dict[str, Any]:
    """The JSON body of an error response: ``{"error": message, "kind": class name}``."""
    if isinstance(error, BaseException):
        return {"error": str(error) or type(error).__name__, "kind": kind or type(error).__name__}
    return {"error": error, "kind": kind or "HTTPError"}
