"""Update a mesh after an edit by re-evaluating only where the field can have changed.

An edit replaces some parts (moved, rotated, scaled, copied, deleted, mixed in) and
shares the rest with the shape before it (parts are immutable, so "unchanged" is object
identity). Where can the decoder's output change?

**What bounds the change: the edited parts' attention weight.** Each attention head
outputs ``o = Σ_p a_p v_p``. Replacing part ``e`` (weight ``a_e`` and value ``v_e``
before, ``a'_e`` and ``v'_e`` after) leaves the other parts' scores alone, so their
weights only renormalise, ``a'_p = a_p (1 - a'_e) / (1 - a_e)``, and

    o' - o = a'_e (v'_e - ō) - a_e (v_e - ō),   ō = Σ_{p≠e} a_p v_p / (1 - a_e),

so ``|o' - o| <= (a_e + a'_e) · max_p |v_p - ō|``: the change is linear in the edited
part's weight, before and after. The layers above are a fixed function of ``o`` (and
of the first layer's change), so ``|Δlogit(x)|`` is at most some constant times
``max(a_e(x), a'_e(x))``. An analytic constant (Lipschitz bounds through four blocks)
would be useless, so it is measured: on the checkpoint shipped before v2 and on v2
(at training steps 4802 and 8111), for move (0.06, 0, 0.04), rotate 20° about y and
scale ×1.2 of the smallest and the largest part of the sample chair and of real chairs
partnet_2320 and partnet_3223 (54 edits, dense 64³ grids before and after, weights as
the field returns them: the mean over heads and layers), the largest logit change at
samples where that weight stays ``<= w`` is 1.18 for ``w = 0.01``, **0.59 for w = 0.005**
(the default) and 0.21 for ``w = 0.002``. So outside
``{x : a_e(x) > w or a'_e(x) > w}`` a sample's sign can only flip inside the surface
band ``|logit| < 0.6``.

Why not the Gaussians: the old rule here (the edited parts' ellipsoids at 3 σ + 0.06)
was unsound, because the distance bias is weak (``w_h`` ≈ 0.2-0.3, see
:mod:`.empty_space`) and softmax lets a part carry weight far from its ellipsoid: on
real chair partnet_3223 up to 642 samples of the 64³ grid changed sign outside it (a
seat move; the largest logit error was 7.9), 919 after scaling the sample chair's seat
(``benchmarks/meshing.py``, the ``legacy`` columns). And a big part's weight does reach
far: the seat's exceeds 0.005 over 36-69 % of the grid, partnet_3223's back on v2 over
99.9 %; the region is genuinely large, but only the samples the sampler needs there
(near the surface) cost a query.

**How the weights are known without querying everything.** Before the edit: the
previous grid keeps the part weights of every sample it queried
(:class:`~splice_neural.meshing.sample_weights.SampleWeights`), so ``a_e`` is exact at
every reusable sample. After the edit: ``a'_e`` is known only where the new field is
queried, so the region is found by a flood fill. Seeds: reusable samples where
``a_e > w``, and those inside the added parts' ellipsoids at ``CORE_SIGMAS`` σ
(``+ CORE_MARGIN``), where their weight is surely high. A stale sample is queried only
when the sampler asks for it (after a move the old surface's samples are not asked
again and cost nothing), except on the sampler's first level and where the last
sampler run relied on it, which are queried at once.
Every queried sample with ``a'_e > w`` makes its reusable neighbours stale: on every
level of the sampler, that level's samples within one of its cells (on the finest, the
26 adjacent samples); the first level is how the fill crosses empty space, and each
finer level is reached from the one above, since the sampler asks a cell's samples only
after its corners. The sampler runs again while a sample it answered from the old field
turned stale (only the numpy work repeats: answers are remembered).
Why a fill finds the region: the weight has no isolated maxima at grid scale (on the
same 54 edits, a sample's weight exceeds the largest of its 26 neighbours' by at most
a factor 1.93, and at 99.99 % of samples by at most 1.04), so ``{a'_e > w}`` is reached
from the part's core through ever heavier samples. That is measured, not proven: the check
is that the result matches a full re-decode (``benchmarks/meshing.py``;
``tests/meshing/test_incremental_checkpoint.py`` on the shipped checkpoint).

A decoder with ``attention_window`` R (:class:`~splice_neural.model.config.ModelConfig`)
gives a part no weight beyond R σ of its Gaussian (masked, at most e⁻⁸⁰ of the largest), so the region above lies inside
the edited parts' R σ ellipsoids, before and after, and the fill stops there. The
bundled ``fast`` decoder has R = 3 (``training/fast_window/``): against the fast decoder
shipped before it, without the window, every edit of the benchmark's 24 re-queries 35-75 %
fewer samples, and moving partnet_3223's back re-queries 18.3k samples (48 % of a full
decode, which skips space from 3 σ for such a decoder) instead of all 53.8k.

Without the Gaussian bias (the paper's plain decoder) the backend reports
``attention_is_local`` False and :func:`~splice_neural.decoding.decode_mesh` decodes in
full. :func:`edit_stale_region` (a fixed analytic region) remains for fields known to
be local, such as the analytic test fields.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

import attrs
import numpy as np
from scipy.ndimage import maximum_filter

from splice_core.part import Part
from splice_core.shape import PartShape
from splice_neural.meshing.corner_grid import GridLogits, GridSpec
from splice_neural.meshing.ellipsoid import ellipsoid_mask, ellipsoids_mask
from splice_neural.meshing.grid_field import GridField

__all__ = [
    "CORE_MARGIN",
    "CORE_SIGMAS",
    "DEFAULT_MARGIN",
    "DEFAULT_SCALE",
    "DEFAULT_WEIGHT_BOUND",
    "FULL_DECODE_SHARE",
    "EditColumns",
    "edit_columns",
    "edit_stale_region",
    "ellipsoid_mask",
    "predicted_share",
    "replaced_parts",
    "resample_after_edit",
    "stale_region",
]

#: A sample keeps its previous logit while the edited parts' weight there (before and
#: after) stays at or below this (see module notes: logit change <= 0.59 measured).
DEFAULT_WEIGHT_BOUND = 0.005
#: Seeds of the flood fill: the added parts' ellipsoids at CORE_SIGMAS σ + CORE_MARGIN.
CORE_SIGMAS = 3.0
CORE_MARGIN = 0.02
#: Sampler runs before giving up and re-querying everything the sampler asks for.
MAX_ROUNDS = 8
#: An update predicted to re-query more than this share of what the previous decode
#: queried decodes in full instead: its flood fill and its many small decoder calls make
#: it cost about as much as a full decode once it re-queries 60-70% of the samples. The
#: prediction (:func:`predicted_share`: the previous samples where the replaced parts'
#: weight exceeded the bound) runs 0.1-0.2 below the share the update then re-queries.
#: At 64³ on the shipped checkpoint, 2 threads (``benchmarks/meshing.py``): the sample
#: chair's seat (prediction 0.56) took 0.42 s from an editor drag's release to its mesh
#: as an update against 0.31 s as a full decode, and partnet_3223's seat (0.44) updated
#: in 0.73-0.92 s against 0.80-1.02 s in full.
FULL_DECODE_SHARE = 0.5
#: The analytic region of :func:`edit_stale_region`: radii ``DEFAULT_SCALE * r + DEFAULT_MARGIN``.
DEFAULT_SCALE = 3.0
DEFAULT_MARGIN = 0.06


@attrs.frozen
class EditColumns:
    """Which attention columns an edit touched.

    Attributes:
        removed: indices (in the shape before) of valid parts the shape after no longer shares.
        added: indices (in the shape after) of valid parts new in it.
        added_parts: those parts, for their ellipsoids.
    """

    removed: tuple[int, ...]
    added: tuple[int, ...]
    added_parts: tuple[Part, ...]


def edit_columns(before: PartShape, after: PartShape) -> EditColumns:
    """The parts an edit replaced, by identity (an edit shares the parts it leaves alone)."""
    old_ids = {id(p) for p in before.parts if p.valid}
    new_ids = {id(p) for p in after.parts if p.valid}
    removed = tuple(i for i, p in enumerate(before.parts) if p.valid and id(p) not in new_ids)
    added = tuple(i for i, p in enumerate(after.parts) if p.valid and id(p) not in old_ids)
    return EditColumns(removed=removed, added=added, added_parts=tuple(after.parts[i] for i in added))


def replaced_parts(before: PartShape, after: PartShape) -> tuple[list[Part], list[Part]]:
    """Valid parts of ``before`` that ``after`` no longer shares, and valid parts new in ``after``."""
    columns = edit_columns(before, after)
    return [before.parts[i] for i in columns.removed], list(columns.added_parts)


def stale_region(
    spec: GridSpec,
    parts: Iterable[Part],
    scale: float = DEFAULT_SCALE,
    margin: float = DEFAULT_MARGIN,
) -> np.ndarray:
    """``spec.shape`` bool: samples inside any of ``parts``' ellipsoids at ``scale`` σ + ``margin``."""
    return ellipsoids_mask(spec, (part.g for part in parts), scale=scale, margin=margin)


def edit_stale_region(
    spec: GridSpec,
    before: PartShape,
    after: PartShape,
    scale: float = DEFAULT_SCALE,
    margin: float = DEFAULT_MARGIN,
) -> np.ndarray:
    """The fixed analytic region (replaced parts' ellipsoids, before and after).

    Sound only for fields whose parts act locally by construction (the analytic test
    fields); a network's update goes through :func:`resample_after_edit`.
    """
    removed, added = replaced_parts(before, after)
    return stale_region(spec, [*removed, *added], scale=scale, margin=margin)


def neighbours(spec: GridSpec, flat: np.ndarray, lattice_step: int) -> np.ndarray:
    """Flat indices of the samples next to (K,) ``flat`` on every sampler level: for each
    spacing ``s`` in 1, 2, 4, ... ``lattice_step`` (the coarsest level's), the samples on
    that level's lattice (indices divisible by ``s`` on every axis) within ``s`` of the
    sample on each axis. ``s = 1`` is the 26 adjacent samples; the coarser levels are how
    a fill reaches samples whose fine neighbours were never evaluated (a coarse-to-fine
    level refined there without the next). Unique, sorted, inside the grid.

    A lattice point is within ``s`` of some sample on every axis exactly where a
    ``(2s+1)³`` maximum filter of the samples' mask is set, so each level is one
    separable filter, over the samples' bounding box only (grown by the largest spacing
    and aligned to it, so every level's lattice lines up with the grid's)."""
    flat = np.asarray(flat, np.int64).reshape(-1)
    if flat.size == 0:
        return flat
    spacings = [1]
    while spacings[-1] * 2 <= max(1, int(lattice_step)):
        spacings.append(spacings[-1] * 2)
    widest = spacings[-1]
    shape = np.array(spec.shape)
    ijk = np.stack(np.unravel_index(flat, spec.shape), axis=1)
    low = np.maximum(ijk.min(axis=0) - widest, 0) // widest * widest
    high = np.minimum(ijk.max(axis=0) + widest + 1, shape)
    box = tuple(slice(a, b) for a, b in zip(low, high, strict=True))
    hot = np.zeros(high - low, dtype=bool)
    hot[tuple((ijk - low).T)] = True
    out = np.zeros_like(hot)
    for spacing in spacings:
        near = maximum_filter(hot, size=2 * spacing + 1, mode="constant", cval=False)
        out[::spacing, ::spacing, ::spacing] |= near[::spacing, ::spacing, ::spacing]
    full = np.zeros(spec.shape, dtype=bool)
    full[box] = out
    return np.flatnonzero(full)


def resample_after_edit(
    wrapper: GridField,
    sample: Callable[[GridField], GridLogits],
    previous: GridLogits,
    columns: EditColumns,
    *,
    lattice_step: int,
    weight_bound: float = DEFAULT_WEIGHT_BOUND,
    full_share: float = FULL_DECODE_SHARE,
    window: float = 0.0,
) -> GridLogits:
    """Sample the edited shape's field, reusing ``previous`` where the edit cannot reach.

    Stale samples are queried only when the sampler asks for them (the old surface's
    samples, no longer needed after a move, cost nothing), except on the first level's
    lattice, which is queried at once so that the fill can cross empty space.

    Args:
        wrapper: the new field over the final grid, built with ``previous``, an all-False
            ``stale``, ``track=list(columns.added)`` and ``record_weights``.
        sample: runs the sampler (dense or coarse-to-fine) over ``wrapper``.
        previous: the grid before the edit, with ``weights``.
        columns: what the edit replaced (:func:`edit_columns`).
        lattice_step: fine samples per cell of the sampler's first (fully evaluated)
            level; 1 for a dense grid.
        weight_bound: ``w`` of the module notes.
        full_share: decode in full when :func:`predicted_share` exceeds this.
        window: the decoder's attention window R in σ, 0 for none. With ``0 < R <=
            CORE_SIGMAS`` the seeds are the whole region already (an added part has no
            weight beyond R σ, and the removed parts' weights are known at every
            reusable sample), so there is no fill: the seeds are marked stale and the
            sampler runs once, asking for them where it needs them.
    Returns:
        The sampler's last :class:`GridLogits` (what a full decode would return, up to the
        bound of the module notes).
    """
    spec = wrapper.spec
    reusable = wrapper.from_previous.reshape(-1)
    old_weight = previous.weights.columns_sum(list(columns.removed), spec.size)
    # A reusable sample without a weight row is one nothing is known about: stale.
    seeds = reusable & ((old_weight > weight_bound) | ~previous.weights.known(spec.size))
    if predicted_share(previous, seeds) > full_share:
        return _decode_in_full(wrapper, sample)
    closed = 0.0 < window <= CORE_SIGMAS
    core = window if closed else CORE_SIGMAS
    for part in columns.added_parts:
        seeds |= reusable & ellipsoid_mask(spec, part.g, scale=core, margin=CORE_MARGIN).reshape(-1)
    if closed:
        wrapper.invalidate(np.flatnonzero(seeds))
        return sample(wrapper)
    fill = _Fill(wrapper, lattice_step, weight_bound)
    fill.mark_stale(np.flatnonzero(seeds))
    for _ in range(MAX_ROUNDS):
        wrapper.answered_from_previous[...] = False
        grid = sample(wrapper)
        stale = fill.expand()
        # Done when no sample the run relied on turned stale: a rerun would repeat it.
        if not wrapper.answered_from_previous.reshape(-1)[stale].any():
            return grid
    # The fill did not settle: nothing answers from the old field any more.
    return _decode_in_full(wrapper, sample)


def _decode_in_full(wrapper: GridField, sample: Callable[[GridField], GridLogits]) -> GridLogits:
    """Run the sampler with nothing answered from the old field (weights still recorded)."""
    wrapper.invalidate(np.flatnonzero(wrapper.from_previous.reshape(-1)))
    return sample(wrapper)


def predicted_share(previous: GridLogits, seeds: np.ndarray) -> float:
    """Share of the previous decode's queries that the update is expected to repeat: of
    the samples ``previous`` queried, those among the (flat) ``seeds``."""
    queried = previous.evaluated.reshape(-1)
    return float((queried & seeds).sum()) / max(1, int(queried.sum()))


class _Fill:
    """The flood fill of :func:`resample_after_edit` over one wrapper's samples."""

    def __init__(self, wrapper: GridField, lattice_step: int, weight_bound: float) -> None:
        self.wrapper, self.step, self.bound = wrapper, int(lattice_step), weight_bound
        spec = wrapper.spec
        on_lattice = np.zeros(spec.shape, dtype=bool)
        on_lattice[:: self.step, :: self.step, :: self.step] = True
        self.lattice = on_lattice.reshape(-1)
        self.expanded = np.zeros(spec.size, dtype=bool)  # hot samples whose neighbours are stale

    def mark_stale(self, flat: np.ndarray) -> None:
        """Samples ``flat`` no longer answer from the old field. Those on the first
        level's lattice, and those the last sampler run relied on (it will ask them
        again), are queried now and the fill continues from the hot ones; the rest are
        queried if and when the sampler asks."""
        used = self.wrapper.answered_from_previous.reshape(-1)
        while flat.size:
            now = flat[self.lattice[flat] | used[flat]]
            self.wrapper.refresh(now)  # before invalidating: refresh skips invalidated samples
            self.wrapper.invalidate(flat)
            flat = self._stale_neighbours(now)

    def expand(self) -> np.ndarray:
        """Mark stale the reusable neighbours of every queried sample found hot since the
        last call (and, through :meth:`mark_stale`, theirs on the lattice); returns them."""
        marked = []
        while True:
            flat = self._stale_neighbours(np.flatnonzero(self.wrapper.fresh.reshape(-1) & ~self.expanded))
            if flat.size == 0:
                break
            marked.append(flat)
            self.mark_stale(flat)
        return np.concatenate(marked) if marked else np.zeros(0, np.int64)

    def _stale_neighbours(self, flat: np.ndarray) -> np.ndarray:
        """Reusable neighbours of the hot samples among the queried ``flat``."""
        wrapper = self.wrapper
        flat = flat[wrapper.fresh.reshape(-1)[flat]]
        hot = flat[(wrapper.tracked[flat] > self.bound) & ~self.expanded[flat]]
        self.expanded[flat] = True
        if hot.size == 0:
            return hot
        near = neighbours(wrapper.spec, hot, self.step)
        return near[wrapper.from_previous.reshape(-1)[near]]
