"""Space no part reaches: the decoder is not asked there, the field is ``EMPTY_LOGIT``.

A grid sample farther than ``EMPTY_SIGMAS`` standard deviations (plus
``EMPTY_MARGIN``, world units) from every valid part's Gaussian, in each part's own
Mahalanobis metric (the ellipsoid with radii ``k·r + margin`` along its axes), is set to
:data:`~splice_core.backend.EMPTY_LOGIT` without a network call.

Why the bound is measured, not derived from the attention bias. The decoder biases
each head's scores by ``-w_h·d_i(x)²`` (``w_h = softplus(raw)``, per head and layer), but
softmax is shift-invariant: far from *every* part all scores drop together and the
weights do not fade to anything; they go to whichever part is relatively nearest.
There is no "value far from all parts" that the bias forces, so an analytic bound
would have to come from the query-key term, and it is far too loose to use: ``w_h`` is
0.21-0.27 in the checkpoint shipped before v2 and 0.23-0.66 in v2 (the large ones in
its first layer), while ``|q·k|/√d`` per part is bounded by 3-62 (from the weights:
LayerNorm output norm times ``‖W_qᵀ k_i‖``), so a part's weight could only be proven
small where ``w·(d_i² - d_j²)`` exceeds some 20-120, i.e. 9-20 σ farther than its
nearest rival. What empties far space is training: every batch has uniform points in
the decoding box labelled by the edit-aware target, empty away from the parts.

So: measured, on dense 128³ grids (2.15 M samples) of the sample chair and three real
test chairs (partnet_2320, 3223, 470), each encoded by the checkpoint that decodes it;
the samples with a positive logit beyond ``k σ + 0.02`` of every part:

=========================  =====  =====  =====  =====  ===========================
checkpoint / shape          k = 3   4      5      6      what they are
=========================  =====  =====  =====  =====  ===========================
before v2 (step 4553)
  sample                     1445   1150   1150   1150   a floater ≥ 6 σ out (≤ 3.2)
  2320                          3      0      0      0
  3223                        978     28      2      1   surface halo, logit ≤ 0.1
  470                        3591      2      0      0
v2 (step 8111)
  sample                      244    244    244    239   floaters (logit ≤ 5.7)
  2320                          0      0      0      0
  3223                        123      2      1      1   surface halo, logit ≤ 0.01
  470                           0      0      0      0
=========================  =====  =====  =====  =====  ===========================

The surface spills past its parts' 3 σ ellipsoids (a halo of up to 0.17 % of the grid
at k = 3 before v2) and is gone by 4-5 σ; what stays beyond 5 σ no longer shrinks with
k: floaters, islands of occupancy away from every part, which the mesh is better
without (at most 0.054 % of the grid, the sample chair before v2). k = 5 is one σ past
where the halo ends (4 σ), at a cost: the skipped share of the 128³ grid is 20-55 % at
k = 5 against 39-67 % at k = 4. Edited shapes (the move / rotate / scale edits of
``benchmarks/meshing.py``) show no halo beyond 5 σ either, but the checkpoint shipped
before v2 can grow larger islands there: scaling the sample chair's seat ×1.2 decodes a
slab between its legs, 0.36 % of the 64³ grid, 5-7 σ from every part.
``benchmarks/empty_space.py`` reruns the measurement.

A decoder with an attention window R (``ModelConfig.attention_window``) gives no part any
weight beyond R σ of it, so beyond R σ of every part its field is the same for every
shape (the point's own encoding through the "nothing here" keys): nothing there belongs
to the shape, and :func:`splice_neural.decoding.decode_mesh` skips from R σ (plus the
margin) instead (:func:`~splice_neural.decoding.empty_sigmas`). For the bundled ``fast``
decoder (R = 3) that cut a 64³ mesh's queries by 21-24 % and a 128³ one's by 14-17 % on
the sample chair, partnet_2320 and partnet_3223, with the same inside samples but 2 of
the 2.1 M of partnet_2320's 128³ grid.

Beyond the decoding box :mod:`.shape_grid` is stricter (only escaping parts' reach
boxes, 2.5 σ + 0.02, whose corners lie at 4.3 σ, inside this ellipsoid), so combining
both keeps its rule there.
"""

from __future__ import annotations

import numpy as np

from splice_core.shape import PartShape
from splice_neural.meshing.corner_grid import GridSpec
from splice_neural.meshing.ellipsoid import ellipsoids_mask

#: Samples beyond ``EMPTY_SIGMAS * r + EMPTY_MARGIN`` of every part are not queried.
EMPTY_SIGMAS = 5.0
EMPTY_MARGIN = 0.02


def reachable(
    spec: GridSpec, shape: PartShape, sigmas: float = EMPTY_SIGMAS, margin: float = EMPTY_MARGIN
) -> np.ndarray:
    """``spec.shape`` bool: samples inside some valid part's grown ellipsoid."""
    return ellipsoids_mask(spec, (part.g for part in shape.parts if part.valid), scale=sigmas, margin=margin)


def empty_space(
    spec: GridSpec, shape: PartShape, sigmas: float = EMPTY_SIGMAS, margin: float = EMPTY_MARGIN
) -> np.ndarray:
    """``spec.shape`` bool: samples no part reaches, to be skipped (see module notes)."""
    return ~reachable(spec, shape, sigmas=sigmas, margin=margin)
