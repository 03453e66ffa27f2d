"""The diffusion features of a diffusion checkpoint, measured with the SPLICE decoder.

Five measurements, each a function returning a plain dictionary, every random choice
seeded (same inputs and seed, same numbers):

1. :func:`generation_metrics` — random generation (per category for a
   category-conditioned model, against that category's real test shapes; else one
   unconditional group against all): valid parts, connected components and the area in
   the largest one per shape; MMD-CD / COV-CD / 1-NNA-CD of the generated surfaces
   against the real test split's ground-truth surface samples, with the real *train*
   split (what a perfect generator would score) and the autoencoded test shapes (the
   decoder's floor) scored the same way beside them.
2. :func:`refine_metrics` — refine of *unedited* real test shapes at t=100 and t=10:
   IoU of the decoded occupancy to the unrefined reconstruction's.
3. :func:`extreme_edit_metrics` — the paper's extreme edit (:func:`stretch_edit`)
   repaired by refine with every part centre held: fragments, stray area and IoU to the
   un-stretched shape, before and after.
4. :func:`completion_metrics` — real test chairs kept to their seat and back parts and
   completed: how many parts each try adds, whether one lies below the seat (a leg),
   and whether the added parts sit inside the decoding box.
5. :func:`diffusion_picture` — 8 generated shapes, 4 completions (held parts grey-blue,
   added parts orange, beside the kept input) and 4 refinements (before | after).

:func:`run_diffusion_evaluation` runs them all with one memoised decoder and writes
``diffusion.json``, ``diffusion.md`` (:func:`markdown_section`) and ``diffusion.png``;
``splice eval --diffusion DIR --data CACHE --out OUTDIR`` is its command line.

Beside this module: :mod:`.diffusion_setup` (settings, real shapes, the seeded diffusion
calls the picture repeats), :mod:`.set_metrics` (MMD / COV / 1-NNA), :mod:`.decoded_shapes`
(memoised decoding, mesh fragments), :mod:`.diffusion_figure`, :mod:`.diffusion_markdown`
and :mod:`.diffusion_targets` (the issue's targets).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import attrs
import numpy as np

from splice_apps.evaluation.decoded_shapes import (
    Decoded,
    MemoisedCheck,
    ShapeDecoder,
    decode_mesh_grid,
    mesh_fragments,
)
from splice_apps.evaluation.diffusion_figure import diffusion_picture
from splice_apps.evaluation.diffusion_markdown import markdown_section
from splice_apps.evaluation.diffusion_setup import (
    DEFAULT_CONFIG,
    DEFAULT_REFINE_HOLD,
    DEFAULT_REFINE_PLAUSIBLE,
    SEAT_WORD,
    Check,
    DiffusionEvalConfig,
    RealShape,
    complete_chair,
    completion_chairs,
    fits,
    generate_group,
    generation_groups,
    label_words,
    load_real_shapes,
    refine_at,
)
from splice_apps.evaluation.diffusion_targets import LARGEST_COMPONENT_SHARE, MIN_VALID_PARTS, REFINE_IOU
from splice_apps.evaluation.set_metrics import expected_mmd_of_draws, mmd_cov_cd, pairwise_chamfer_x1000, set_scores
from splice_core.backend import DECODING_BOX
from splice_core.geometry import ENDPOINT_RADIUS
from splice_core.shape import PartShape
from splice_neural.diffusion import DiffusionModel, refine_shape
from splice_neural.diffusion.coincident import MAX_COINCIDENT_PAIRS, coincident_pairs
from splice_neural.diffusion.piercing import piercing_pairs
from splice_neural.metrics.iou import iou
from splice_neural.metrics.sampling import sample_surface
from splice_ops.scale import scale_gaussian_world

__all__ = [
    "DiffusionEvalConfig",
    "RealShape",
    "completion_metrics",
    "decode_mesh_grid",
    "diffusion_picture",
    "evaluate_diffusion",
    "extreme_edit_metrics",
    "generation_metrics",
    "load_real_shapes",
    "markdown_section",
    "memoriser_reference",
    "mesh_fragments",
    "mmd_cov_cd",
    "pooled_scores",
    "pairwise_chamfer_x1000",
    "refine_metrics",
    "run_diffusion_evaluation",
    "stretch_edit",
]

#: Reports progress lines (e.g. ``print`` to stderr).
Progress = Callable[[str], None]


# --- helpers ------------------------------------------------------------------------------


def _clouds_of_records(shapes: Sequence[RealShape], n_points: int, seed: int) -> list[np.ndarray]:
    """(n_points, 3) float64 subsample of each shape's ground-truth surface points."""
    clouds = []
    for k, real in enumerate(shapes):
        points = np.asarray(real.surface_points, np.float64)
        pick = np.random.default_rng([seed, k]).choice(len(points), min(n_points, len(points)), replace=False)
        clouds.append(points[pick])
    return clouds


def _clouds_of_decoded(decoded: Sequence[Decoded], n_points: int, seed: int) -> list[np.ndarray]:
    """Surface samples of each non-empty decoded mesh (empty meshes are left out)."""
    return [sample_surface(d.mesh, n_points, seed + k) for k, d in enumerate(decoded) if len(d.mesh.faces)]


def _mean(values: Iterable[float]) -> float:
    finite = [float(v) for v in values if v is not None and math.isfinite(v)]
    return float(np.mean(finite)) if finite else float("nan")


def _ratio(value: float, reference: float) -> float:
    return (
        float(value / reference)
        if math.isfinite(value) and math.isfinite(reference) and reference > 0
        else float("nan")
    )


# --- 1. generation -----------------------------------------------------------------------


def structure_row(shape: PartShape, decoded: Decoded) -> dict[str, Any]:
    """Valid parts and mesh fragments of one generated shape, and whether it is well
    formed (>= ``MIN_VALID_PARTS`` parts, >= ``LARGEST_COMPONENT_SHARE`` of the area in
    the largest component; an empty mesh never is). ``piercings``: pairs of a part
    piercing a flat one (:mod:`splice_neural.diffusion.piercing`), which well formed does
    not see (the well-formedness check of generation refuses them); ``coincident_pairs``:
    pairs of near-identical parts on top of each other (:mod:`splice_neural.diffusion.
    coincident`; the check refuses more than one)."""
    fragments = mesh_fragments(decoded.mesh)
    largest = fragments["largest_area_fraction"]
    well_formed = shape.n_valid >= MIN_VALID_PARTS and math.isfinite(largest) and largest >= LARGEST_COMPONENT_SHARE
    draws = int(shape.metadata.get("draws", 1))
    return {
        "valid_parts": shape.n_valid,
        **fragments,
        "well_formed": bool(well_formed),
        "piercings": len(piercing_pairs(shape)),
        "coincident_pairs": len(coincident_pairs(shape)),
        "draws": draws,
    }


def _structure_summary(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    return {
        "shapes": len(rows),
        "well_formed_fraction": _mean(float(r["well_formed"]) for r in rows),
        "at_least_min_parts_fraction": _mean(float(r["valid_parts"] >= MIN_VALID_PARTS) for r in rows),
        "valid_parts_mean": _mean(r["valid_parts"] for r in rows),
        "components_mean": _mean(r["components"] for r in rows),
        "largest_area_fraction_mean": _mean(r["largest_area_fraction"] for r in rows),
        "pierced_fraction": _mean(float(r.get("piercings", 0) > 0) for r in rows),
        "crowded_fraction": _mean(float(r.get("coincident_pairs", 0) > MAX_COINCIDENT_PAIRS) for r in rows),
        "draws_mean": _mean(r.get("draws", 1) for r in rows),
    }


def memoriser_reference(
    pool: Sequence[RealShape], decoder: ShapeDecoder, references: Sequence[np.ndarray], config: DiffusionEvalConfig
) -> dict[str, Any]:
    """What a generator that only repeats training shapes would score: the expected MMD-CD
    of ``config.n_generate`` shapes drawn at random (with replacement) from the whole train
    ``pool`` of the group, as ground truth and, where the pool is encoded, through
    ``decoder`` (:func:`~splice_apps.evaluation.set_metrics.expected_mmd_of_draws`).

    The train-split reference beside it scores ``n_generate`` *distinct* train shapes, so
    it sits below what even a perfect copy of the training distribution reaches on average
    with as many draws.

    Returns:
        ``pool`` (shapes), ``draws``, ``ground_truth_mmd_cd_x1000`` and
        ``autoencoded_mmd_cd_x1000`` (None when no pool shape is encoded, or the pool is empty).
    """
    out: dict[str, Any] = {
        "pool": len(pool),
        "draws": config.n_generate,
        "ground_truth_mmd_cd_x1000": None,
        "autoencoded_mmd_cd_x1000": None,
    }
    if not pool or not references:
        return out
    truth = _clouds_of_records(pool, config.n_points, config.seed + 2)
    truth_distances = pairwise_chamfer_x1000(truth, references)
    out["ground_truth_mmd_cd_x1000"] = expected_mmd_of_draws(truth_distances, config.n_generate)
    encoded = [decoder(s.shape) for s in pool if s.shape is not None]
    decoded = _clouds_of_decoded(encoded, config.n_points, config.seed + 2)
    if decoded:
        out["autoencoded_mmd_cd_x1000"] = expected_mmd_of_draws(
            pairwise_chamfer_x1000(decoded, references), config.n_generate
        )
    return out


def generation_metrics(
    model: DiffusionModel,
    decoder: ShapeDecoder,
    test: Sequence[RealShape],
    train: Sequence[RealShape],
    config: DiffusionEvalConfig = DEFAULT_CONFIG,
    check: Check | None = None,
) -> dict[str, Any]:
    """Structure and distribution quality of ``config.n_generate`` generated shapes per group.

    Args:
        model: the diffusion model.
        decoder: decodes every shape (its resolution is the meshing resolution).
        test: real test shapes (the references; encoded ones also give the decoder floor).
        train: real train shapes; ``n_generate`` of each group's (a seeded pick) are scored
            against the test shapes as the reference a perfect generator would reach, and,
            when they are encoded, decoded again as the reference it would reach through
            ``decoder``.
        config: sizes and seed.
        check: the generation's well-formedness check (``splice generate``'s); None keeps
            every first draw.
    Returns:
        ``groups`` (name -> ``category``, ``structure`` summary, ``generated``,
        ``train_reference``, ``autoencoded_train_reference`` (None when ``train`` is not
        encoded) and ``autoencoded_reference`` set scores, ``mmd_ratio_to_train``,
        ``mmd_ratio_to_autoencoded_train``, ``memoriser_reference`` (see
        :func:`memoriser_reference`) and ``mmd_ratio_memoriser_to_train`` (its
        autoencoded MMD over the train-split MMD: where a generator that copies training
        shapes lands on the issue's ratio), per-shape ``rows``), ``pooled`` (:func:`pooled_scores`
        over all groups; None with one group) and ``summary`` (structure over all groups).
    """
    groups: dict[str, Any] = {}
    all_rows: list[dict[str, Any]] = []
    clouds: dict[str, list[np.ndarray]] = {"generated": [], "train": [], "autoencoded_train": [], "references": []}
    for category in generation_groups(model, (s.category for s in test)):
        refs = [s for s in test if category is None or s.category == category]
        pool = [s for s in train if category is None or s.category == category]
        picked = [pool[i] for i in np.random.default_rng(config.seed).permutation(len(pool))[: config.n_generate]]
        shapes = generate_group(model, config, category, check)
        decoded = [decoder(shape) for shape in shapes]
        rows = [structure_row(shape, d) for shape, d in zip(shapes, decoded, strict=True)]
        references = _clouds_of_records(refs, config.n_points, config.seed)
        generated_clouds = _clouds_of_decoded(decoded, config.n_points, config.seed)
        train_clouds = _clouds_of_records(picked, config.n_points, config.seed + 1)
        generated = set_scores(generated_clouds, references)
        train_reference = set_scores(train_clouds, references)
        encoded = [decoder(s.shape) for s in refs if s.shape is not None]
        picked_encoded = [decoder(s.shape) for s in picked if s.shape is not None]
        autoencoded_clouds = _clouds_of_decoded(picked_encoded, config.n_points, config.seed + 1)
        autoencoded_train = set_scores(autoencoded_clouds, references) if picked_encoded else None
        for key, group_clouds in (
            ("generated", generated_clouds),
            ("train", train_clouds),
            ("autoencoded_train", autoencoded_clouds),
            ("references", references),
        ):
            clouds[key] += group_clouds
        memoriser = memoriser_reference(pool, decoder, references, config)
        copied = memoriser["autoencoded_mmd_cd_x1000"]
        groups[category or "all"] = {
            "category": category,
            "structure": _structure_summary(rows),
            "generated": generated | {"empty": sum(1 for d in decoded if len(d.mesh.faces) == 0)},
            "train_reference": train_reference,
            "autoencoded_reference": set_scores(_clouds_of_decoded(encoded, config.n_points, config.seed), references),
            "mmd_ratio_to_train": _ratio(generated["mmd_cd_x1000"], train_reference["mmd_cd_x1000"]),
            "autoencoded_train_reference": autoencoded_train,
            "mmd_ratio_to_autoencoded_train": None
            if autoencoded_train is None
            else _ratio(generated["mmd_cd_x1000"], autoencoded_train["mmd_cd_x1000"]),
            "memoriser_reference": memoriser,
            "mmd_ratio_memoriser_to_train": None if copied is None else _ratio(copied, train_reference["mmd_cd_x1000"]),
            "rows": rows,
        }
        all_rows += rows
    every_encoded = all(g["autoencoded_train_reference"] is not None for g in groups.values())
    pooled = pooled_scores(clouds, encoded_train=every_encoded) if len(groups) > 1 else None
    return {"groups": groups, "pooled": pooled, "summary": _structure_summary(all_rows)}


def pooled_scores(clouds: dict[str, list[np.ndarray]], encoded_train: bool = True) -> dict[str, Any]:
    """The set metrics of every group's clouds together against every group's references.

    This is how generation was first measured, with one unconditional model (one set of
    generated shapes against all real test shapes, as many train shapes beside it); a
    per-category model is scored the same way by pooling its groups. A generated shape
    may then be nearest to a reference of another category, and the categories weigh by
    their references (chairs most).

    Args:
        clouds: ``generated``, ``train`` (the groups' train-split picks), ``autoencoded_train``
            (those, encoded and decoded) and ``references`` (the groups' test shapes),
            each a list of (N_i, 3) clouds.
        encoded_train: whether ``autoencoded_train`` holds every group's encoded picks
            (else its scores are None).
    Returns:
        ``generated``, ``train_reference``, ``autoencoded_train_reference`` set scores,
        ``mmd_ratio_to_train`` and ``mmd_ratio_to_autoencoded_train``.
    """
    references = clouds["references"]
    generated = set_scores(clouds["generated"], references)
    train = set_scores(clouds["train"], references)
    autoencoded = set_scores(clouds["autoencoded_train"], references) if encoded_train else None
    return {
        "generated": generated,
        "train_reference": train,
        "autoencoded_train_reference": autoencoded,
        "mmd_ratio_to_train": _ratio(generated["mmd_cd_x1000"], train["mmd_cd_x1000"]),
        "mmd_ratio_to_autoencoded_train": None
        if autoencoded is None
        else _ratio(generated["mmd_cd_x1000"], autoencoded["mmd_cd_x1000"]),
    }


# --- 2. refine of unedited shapes --------------------------------------------------------

#: Suffixes of the refine rows made with something held: refine's default (``keep=plausible``:
#: the plausible parts whole, the centres of the rest), every centre (``keep=positions``)
#: and every pose (``keep=poses``), each with its (held components, keep_plausible). Rows
#: without one are the free refine (``keep=none``).
PLAUSIBLE_KEPT = "_plausible_kept"
POSITIONS_HELD = "_positions_held"
POSES_HELD = "_poses_held"
HELD_MODES = {
    PLAUSIBLE_KEPT: (DEFAULT_REFINE_HOLD, DEFAULT_REFINE_PLAUSIBLE),
    POSITIONS_HELD: (("center",), False),
    POSES_HELD: (("center", "radii", "rotation"), False),
}


def refine_metrics(
    model: DiffusionModel,
    decoder: ShapeDecoder,
    shapes: Sequence[PartShape],
    ts: Sequence[int] = (100, 10),
    seed: int = 0,
) -> dict[str, Any]:
    """IoU of each refined shape's decoded occupancy to the unrefined reconstruction's.

    Args:
        shapes: encoded (unedited) shapes; shape ``k`` is refined with seed ``seed + k``.
        ts: noise levels of free refines (each a separate refine of the original); the
            first is also refined with the centres held and with every pose held.
    Returns:
        ``shapes``, ``t``, per-shape ``rows`` (``iou_t{t}``, and ``iou_t{t}{suffix}`` for
        the first ``t`` with each suffix of :data:`HELD_MODES`) and ``summary`` per such
        key (``t{t}``, ``t{t}_plausible_kept``, ``t{t}_positions_held``, ``t{t}_poses_held``): ``iou_mean``,
        ``iou_min``, ``at_target_fraction`` (IoU >= ``REFINE_IOU``).
    """
    rows = []
    keys = [f"t{t}" for t in ts] + ([f"t{ts[0]}{suffix}" for suffix in HELD_MODES] if ts else [])
    for k, shape in enumerate(shapes):
        before = decoder(shape).occupied
        row: dict[str, Any] = {"name": shape.metadata.get("name", str(k)), "parts": shape.n_valid}
        for t in ts:
            row[f"iou_t{t}"] = iou(decoder(refine_at(model, shape, t, seed + k)).occupied, before)
        for suffix, (hold, plausible) in HELD_MODES.items() if ts else ():
            held = refine_at(model, shape, ts[0], seed + k, hold=hold, keep_plausible=plausible)
            row[f"iou_t{ts[0]}{suffix}"] = iou(decoder(held).occupied, before)
        rows.append(row)
    summary = {}
    for key in keys:
        values = [r[f"iou_{key}"] for r in rows]
        summary[key] = {
            "iou_mean": _mean(values),
            "iou_min": float(min(values)) if values else float("nan"),
            "at_target_fraction": _mean(float(v >= REFINE_IOU) for v in values),
        }
    return {"shapes": len(rows), "t": list(ts), "rows": rows, "summary": summary}


# --- 3. extreme-edit repair -------------------------------------------------------------


def stretch_edit(shape: PartShape, stretch: float = 2.0, squash: float = 0.6) -> PartShape:
    """The paper's extreme edit: part centres stretched ×``stretch`` along x about the shape's
    mean centre, and each part scaled ×``squash`` along world y and z about its own centre."""
    valid = list(shape.valid_indices)
    middle = np.mean([shape.parts[i].g.center for i in valid], axis=0)
    factors = np.array([1.0, squash, squash])
    replacements = {}
    for i in valid:
        g = shape.parts[i].g
        g = scale_gaussian_world(g, factors, g.center)
        moved = middle + np.array([stretch, 1.0, 1.0]) * (g.center - middle)
        replacements[i] = shape.parts[i].with_pose(g.translated(moved - g.center))
    return shape.replace_parts(replacements)


def extreme_edit_metrics(
    model: DiffusionModel,
    decoder: ShapeDecoder,
    shapes: Sequence[PartShape],
    stretch: float = 2.0,
    squash: float = 0.6,
    t: int = 100,
    seed: int = 0,
) -> dict[str, Any]:
    """:func:`stretch_edit` each shape and refine it as ``refine`` does by default (the
    plausible parts held whole, every other part's centre held, so the model cannot simply
    undo the stretch; seed ``seed + k``).

    Returns:
        ``shapes``, the edit's settings, per-shape ``rows`` and their ``mean``: for
        ``original``, ``edited`` and ``refined`` the fragments (:func:`mesh_fragments`),
        and for the latter two ``iou_to_unstretched`` (decoded occupancy against the
        original's).
    """
    rows = []
    for k, shape in enumerate(shapes):
        edited = stretch_edit(shape, stretch, squash)
        refined = refine_shape(model, edited, t=t, keep_positions=True, keep_plausible=True, seed=seed + k)
        original = decoder(shape)
        row: dict[str, Any] = {"original": mesh_fragments(original.mesh)}
        for name, state in (("edited", edited), ("refined", refined)):
            decoded = decoder(state)
            row[name] = mesh_fragments(decoded.mesh) | {"iou_to_unstretched": iou(decoded.occupied, original.occupied)}
        rows.append(row)
    mean = {
        name: {key: _mean(r[name][key] for r in rows) for key in rows[0][name]} if rows else {}
        for name in ("original", "edited", "refined")
    }
    return {"shapes": len(rows), "stretch": stretch, "squash": squash, "t": t, "rows": rows, "mean": mean}


# --- 4. completion -----------------------------------------------------------------------


def vertical_half_extent(shape: PartShape, index: int) -> float:
    """Half the world-y extent of part ``index``'s ellipsoid at ``ENDPOINT_RADIUS`` σ
    (y is up in the canonical frame): ``k · ||R[1, :] ⊙ r||``."""
    g = shape.parts[index].g
    return float(ENDPOINT_RADIUS * np.linalg.norm(g.rotation[1] * g.radii))


def seat_bottom(shape: PartShape, indices: Sequence[int]) -> float:
    """Lowest y of the seat parts among ``indices`` (centre y minus half the vertical extent)."""
    seats = [i for i in indices if SEAT_WORD in label_words(shape.parts[i].label)]
    return min(float(shape.parts[i].g.center[1]) - vertical_half_extent(shape, i) for i in seats)


def completion_try(completed: PartShape, n_kept: int, bottom: float) -> dict[str, Any]:
    """One completion (held parts first, as :func:`complete_shapes` returns them): parts
    added, how many have their centre below ``bottom`` (legs), and the share of added
    centres inside ``DECODING_BOX`` (NaN when none was added)."""
    added = completed.valid_indices[n_kept:]
    centres = np.array([completed.parts[i].g.center for i in added]).reshape(-1, 3)
    low, high = DECODING_BOX
    inside = np.all((centres >= low) & (centres <= high), axis=1)
    below = int(np.sum(centres[:, 1] < bottom))
    return {
        "added": len(added),
        "added_any": bool(added),
        "below_seat": below,
        "legs": below > 0,
        "in_box_fraction": float(inside.mean()) if len(added) else float("nan"),
    }


def completion_metrics(
    model: DiffusionModel, shapes: Sequence[PartShape], config: DiffusionEvalConfig = DEFAULT_CONFIG
) -> dict[str, Any]:
    """Complete every chair of ``shapes`` kept to its seat and back parts.

    Chairs are the shapes with ``category`` metadata ``chair`` whose labels name both a
    seat and a back part (:func:`completion_keep`); chair ``k`` gets
    ``config.completion_tries`` completions with seed ``config.seed + k``.

    Returns:
        per-chair ``rows`` (``kept``, ``removed``, ``tries`` as :func:`completion_try`,
        ``tries_with_legs``) and a ``summary``: ``chairs``, ``tries``,
        ``adds_parts_fraction``, ``added_mean``, ``legs_fraction`` (tries with a part
        below the seat), ``chairs_with_legs_in_3_of_4`` (tries_with_legs >= 3/4 of the
        tries), ``added_in_box_fraction`` (over all added parts).
    """
    rows = []
    for k, (shape, keep) in enumerate(completion_chairs(model, shapes)):
        bottom = seat_bottom(shape, keep)
        tries = [completion_try(c, len(keep), bottom) for c in complete_chair(model, shape, keep, config, k)]
        rows.append(
            {
                "name": shape.metadata.get("name", str(k)),
                "kept": len(keep),
                "removed": shape.n_valid - len(keep),
                "tries": tries,
                "tries_with_legs": sum(t["legs"] for t in tries),
            }
        )
    tries = [t for r in rows for t in r["tries"]]
    added = sum(t["added"] for t in tries)
    in_box = sum(t["in_box_fraction"] * t["added"] for t in tries if t["added"])
    summary = {
        "chairs": len(rows),
        "tries": len(tries),
        "adds_parts_fraction": _mean(float(t["added_any"]) for t in tries),
        "added_mean": _mean(t["added"] for t in tries),
        "legs_fraction": _mean(float(t["legs"]) for t in tries),
        "chairs_with_legs_in_3_of_4": sum(r["tries_with_legs"] >= 0.75 * config.completion_tries for r in rows),
        "added_in_box_fraction": float(in_box / added) if added else float("nan"),
    }
    return {"rows": rows, "summary": summary}


# --- everything --------------------------------------------------------------------------


def evaluate_diffusion(
    model: DiffusionModel,
    decoder: ShapeDecoder,
    test: Sequence[RealShape],
    train: Sequence[RealShape],
    config: DiffusionEvalConfig = DEFAULT_CONFIG,
    progress: Progress | None = None,
    check: Check | None = None,
) -> dict[str, Any]:
    """All four measurements (see the module docstring) on one decoder.

    Args:
        test: real test shapes, encoded (``load_real_shapes(data, "test", encoder)``).
        train: real train shapes (surface points only are used).
        check: generation's well-formedness check (see :func:`generation_metrics`).
    Returns:
        ``config``, ``model`` (its diffusion config), ``resolution``, ``generation_tries``
        (draws per generated shape at most: 1 without a check), ``generation``,
        ``refine``, ``extreme_edit``, ``completion``, ``seconds`` (per measurement).
    """
    say = progress or (lambda line: None)
    encoded = [s.shape for s in test if s.shape is not None]
    fitting = [s for s in encoded if fits(model, s)]
    refine_shapes = fitting if config.n_refine is None else fitting[: config.n_refine]
    results: dict[str, Any] = {
        "config": attrs.asdict(config),
        "model": model.config.to_dict(),
        "resolution": decoder.resolution,
        "real_test_shapes": len(test),
        "real_train_shapes": len(train),
        "skipped_too_many_parts": len(encoded) - len(fitting),
        "generation_tries": config.generation_tries if check is not None else 1,
    }
    seconds: dict[str, float] = {}
    measurements: list[tuple[str, Callable[[], dict[str, Any]]]] = [
        ("refine", lambda: refine_metrics(model, decoder, refine_shapes, config.refine_ts, config.seed)),
        ("generation", lambda: generation_metrics(model, decoder, test, train, config, check)),
        ("extreme_edit", lambda: extreme_edit_metrics(model, decoder, fitting[: config.n_extreme], seed=config.seed)),
        ("completion", lambda: completion_metrics(model, encoded, config)),
    ]
    for name, measure in measurements:
        say(f"diffusion eval: {name} ...")
        start = time.perf_counter()
        results[name] = measure()
        seconds[name] = round(time.perf_counter() - start, 2)
        say(f"diffusion eval: {name} done in {seconds[name]} s ({decoder.decodes} shapes decoded so far)")
    results["seconds"] = seconds
    return results


def json_ready(value: Any) -> Any:
    """``value`` with NumPy scalars made Python numbers and non-finite floats None (strict JSON)."""
    if isinstance(value, dict):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_ready(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def run_diffusion_evaluation(
    out_dir: str | Path,
    model: DiffusionModel,
    backend: Any,
    data: str | Path,
    encoder: Any | None = None,
    config: DiffusionEvalConfig = DEFAULT_CONFIG,
    progress: Progress | None = None,
    source: str = "",
) -> dict[str, Path]:
    """Measure, draw and write ``diffusion.json``, ``diffusion.md`` and ``diffusion.png``.

    Args:
        out_dir: output folder (created).
        model: the diffusion model; its ``latent_dim`` must match the encoder's.
        backend: decoder backend; ``encoder`` defaults to its ``model``.
        data: prepared dataset folder with real test (and train) shapes.
        source: where the diffusion model came from, named in the markdown.
    Returns:
        ``json``, ``markdown``, ``picture`` -> the paths written.
    Raises:
        InvalidValueError: no encoder, or latent sizes that do not match.
    """
    from splice_core.atomic import write_text_atomic
    from splice_core.errors import InvalidValueError
    from splice_neural.render import save_png

    encoder = encoder if encoder is not None else getattr(backend, "model", None)
    if encoder is None:
        raise InvalidValueError("the diffusion evaluation needs a SPLICE model to encode the real test shapes")
    if encoder.config.latent_dim != model.config.latent_dim:
        raise InvalidValueError(
            f"the decoder's latent size {encoder.config.latent_dim} does not match the diffusion model's "
            f"{model.config.latent_dim}"
        )
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    decoder = ShapeDecoder(backend, config.resolution)
    test = load_real_shapes(data, "test", encoder)
    train = load_real_shapes(data, "train", encoder)
    check = None
    if config.generation_tries > 1:
        from splice_neural.diffusion.well_formed import well_formed_check_for

        check = MemoisedCheck(well_formed_check_for(encoder))
    results = evaluate_diffusion(model, decoder, test, train, config, progress, check) | {"source": source}
    start = time.perf_counter()
    image = diffusion_picture(model, decoder, [s.shape for s in test if s.shape is not None], config, check=check)
    results["seconds"]["picture"] = round(time.perf_counter() - start, 2)
    paths = {"json": out / "diffusion.json", "markdown": out / "diffusion.md", "picture": out / "diffusion.png"}
    save_png(image, paths["picture"])
    write_text_atomic(paths["json"], json.dumps(json_ready(results), indent=2) + "\n")
    write_text_atomic(paths["markdown"], markdown_section(results, picture=paths["picture"].name))
    return paths


def run_from_args(args: argparse.Namespace) -> int:
    """``splice eval --diffusion DIR --data CACHE --out OUTDIR``; returns the exit code."""
    from splice_apps.evaluation.fidelity import bf16_wanted
    from splice_core.errors import SpliceError
    from splice_neural.decoding import load_model, make_backend
    from splice_neural.diffusion import load_diffusion

    if not args.out:
        print("error: --diffusion needs --out OUTDIR (the folder for diffusion.json, .md and .png)", file=sys.stderr)
        return 2
    tries = {} if args.generation_tries is None else {"generation_tries": args.generation_tries}
    try:
        config = DiffusionEvalConfig(n_generate=args.n_generate, resolution=args.resolution, seed=args.seed, **tries)
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    try:
        model = load_diffusion(args.diffusion)
        encoder = load_model(args.checkpoint)
        backend = make_backend("eager", model=encoder, device="cpu", autocast_bf16=bf16_wanted(args))
        paths = run_diffusion_evaluation(
            args.out,
            model,
            backend,
            args.data,
            encoder,
            config,
            progress=lambda line: print(line, file=sys.stderr, flush=True),
            source=str(args.diffusion),
        )
    except (SpliceError, ValueError, OSError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 1
    print(json.dumps({name: str(path) for name, path in paths.items()}))
    return 0
