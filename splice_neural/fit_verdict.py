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
        before, after = (_distance_text(x) for x in str(distance).split(" -> "))
        measure = f"mesh Chamfer distance to your surface ×1000: encoder {before}, kept {after}"
    else:
        measure = f"held-out loss {metadata.get('fit_held_out_loss')}"
    if kept == "fitted":
        return f"kept the fit ({measure})"
    if kept == "partly":
        return f"kept the fit for {metadata.get('fit_parts_fitted')} parts, the encoder's codes elsewhere ({measure})"
    return f"kept the encoder's codes, the fit did not come closer ({measure})"


def _distance_text(recorded: str) -> str:
    """A judged Chamfer distance ×1000 for the line; a mesh with no surface (the judge
    records an infinite distance) is said so rather than as ``inf``."""
    value = float(recorded)
    return f"{1000.0 * value:.2f}" if value != float("inf") else "no surface"
