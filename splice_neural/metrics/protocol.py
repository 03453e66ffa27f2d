"""The whole reconstruction protocol in one call: :func:`compare_meshes`.

See docs/architecture.md, "Evaluation protocol".
"""

from __future__ import annotations

import numpy as np

from splice_core.errors import InvalidValueError
from splice_neural.metrics._common import MeshLike
from splice_neural.metrics.accuracy import accuracy_x1000
from splice_neural.metrics.chamfer import chamfer_distance_x1000
from splice_neural.metrics.emd import EMD_POINTS, emd_x1000
from splice_neural.metrics.normalize import icp, normalize_mesh
from splice_neural.metrics.sampling import sample_surface

#: Surface samples per shape for CD and ACC.
CD_POINTS = 30000


def compare_meshes(
    pred: MeshLike,
    gt: MeshLike,
    n_points: int = CD_POINTS,
    n_emd: int = EMD_POINTS,
    align: bool = True,
    seed: int = 0,
) -> dict[str, float]:
    """Compare an output mesh with a ground-truth mesh by the evaluation protocol of docs/architecture.md.

    1. Normalise each mesh on its own (:func:`~splice_neural.metrics.normalize.normalize_mesh`:
       surface centroid to the origin, largest bounding-box side to 1).
    2. Sample ``n_points`` area-weighted surface points on each. The two meshes get
       independent random streams (children of ``numpy.random.SeedSequence(seed)``),
       so ``compare_meshes(gt, gt)`` is the self-sampling floor, not 0.
    3. If ``align``, move the output samples onto the ground-truth samples with rigid
       ICP (:func:`~splice_neural.metrics.normalize.icp`).
    4. ``cd``: Chamfer distance ×1000 on all samples; ``acc``: 90th-percentile
       output→ground-truth distance ×1000 on all samples; ``emd``: EMD ×1000 on
       ``n_emd`` points drawn from each sample set (a third seeded stream).

    Args:
        pred: output mesh, :class:`trimesh.Trimesh` or ``(vertices (V, 3), faces (F, 3))``.
        gt: ground-truth mesh, same forms.
        n_points: samples per shape for CD, ACC and ICP.
        n_emd: points per set for EMD, <= ``n_points``.
        align: run ICP after normalisation.
        seed: the only source of randomness; same inputs and seed, same numbers.
    Returns:
        ``{"cd": float, "emd": float, "acc": float}``, all already ×1000.
    """
    if n_emd > n_points:
        raise InvalidValueError(f"n_emd ({n_emd}) must be <= n_points ({n_points})")
    pred_seq, gt_seq, emd_seq = np.random.SeedSequence(seed).spawn(3)
    pv, pf, _, _ = normalize_mesh(pred)
    gv, gf, _, _ = normalize_mesh(gt)
    pred_pts = sample_surface((pv, pf), n_points, np.random.default_rng(pred_seq))
    gt_pts = sample_surface((gv, gf), n_points, np.random.default_rng(gt_seq))
    if align:
        pred_pts, _ = icp(pred_pts, gt_pts)
    emd_seed = int(emd_seq.generate_state(1)[0])
    return {
        "cd": chamfer_distance_x1000(pred_pts, gt_pts),
        "emd": emd_x1000(pred_pts, gt_pts, n_points=n_emd, seed=emd_seed),
        "acc": accuracy_x1000(pred_pts, gt_pts),
    }
