"""What a fit decided, in one line for a user (torch-free: the CLI and the server print it)."""

from __future__ import annotations

from typing import Any


def fit_verdict(metadata: dict[str, Any]) -> str:
    """One line for a user on what the fit recorded in ``metadata`` decided ("" when the
    shape was not fitted, or fitted before the fit judged itself)."""
    kept = metadata.get("fit_kept")
    if kept is None:
        return ""
    if str(metadata.get("fit_steps")) == "0":
        return "no fitting step ran within the budget; kept the encoder's codes"
    distance = metadata.get("fit_surface_distance")
    if distance is not None:
        before, after = (1000.0 * float(x) for x in str(distance).split(" -> "))
        measure = f"mesh Chamfer distance to your surface ×1000: encoder {before:.2f}, kept {after:.2f}"
    else:
        measure = f"held-out loss {metadata.get('fit_held_out_loss')}"
    if kept == "fitted":
        return f"kept the fit ({measure})"
    if kept == "partly":
        return f"kept the fit for {metadata.get('fit_parts_fitted')} parts, the encoder's codes elsewhere ({measure})"
    return f"kept the encoder's codes, the fit did not come closer ({measure})"
