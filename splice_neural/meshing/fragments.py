"""How many pieces a mesh falls into and how its area splits between them."""

from __future__ import annotations

from typing import Any

import numpy as np


def mesh_fragments(mesh: Any) -> dict[str, float]:
    """Connected components of a mesh (faces sharing an edge) and how its area splits.

    Args:
        mesh: a ``trimesh.Trimesh`` (faces (F, 3)).
    Returns:
        ``components`` (0 for an empty mesh), ``largest_area_fraction`` (share of the
        area in the largest component) and ``stray_area_fraction`` (1 minus that); both
        fractions NaN for an empty mesh.
    """
    import trimesh

    if len(mesh.faces) == 0:
        return {"components": 0, "largest_area_fraction": float("nan"), "stray_area_fraction": float("nan")}
    labels = trimesh.graph.connected_component_labels(mesh.face_adjacency, node_count=len(mesh.faces))
    area = np.bincount(labels, weights=mesh.area_faces)
    largest = float(area.max() / area.sum()) if area.sum() > 0 else float("nan")
    return {"components": int(len(area)), "largest_area_fraction": largest, "stray_area_fraction": 1.0 - largest}
