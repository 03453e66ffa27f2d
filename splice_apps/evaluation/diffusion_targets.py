"""The targets issue 15 sets for the diffusion features, and whether results meet them.

:func:`target_rows` reads the dictionary :func:`splice_apps.evaluation.diffusion_eval.
evaluate_diffusion` returns; every row says what was measured, its value, the target
and whether it is met (None when the value could not be measured, e.g. no chairs).
"""

from __future__ import annotations

import math
from typing import Any

#: Refine (t=100) of an unedited real test shape keeps this IoU to its reconstruction.
REFINE_IOU = 0.8
#: A generated shape is well formed with at least this many valid parts ...
MIN_VALID_PARTS = 4
#: ... and at least this share of its mesh area in one connected component.
LARGEST_COMPONENT_SHARE = 0.9
#: Share of generated shapes that must be well formed.
WELL_FORMED_SHARE = 0.9
#: Generation MMD-CD at most this multiple of the real train split's MMD-CD.
MMD_TO_TRAIN_RATIO = 1.5
#: Generation COV-CD at least this.
COVERAGE = 0.5
#: Completion of a chair kept to seat + back adds legs in this share of tries (3 of 4).
LEG_TRIES_SHARE = 0.75


def _finite(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _row(measure: str, value: Any, target: str, met: bool | None) -> dict[str, Any]:
    return {"measure": measure, "value": value, "target": target, "met": met}


def _at_least(value: Any, threshold: float) -> bool | None:
    return bool(value >= threshold) if _finite(value) else None


def _at_most(value: Any, threshold: float) -> bool | None:
    return bool(value <= threshold) if _finite(value) else None


def _falls(before: Any, after: Any) -> bool | None:
    return bool(after < before) if _finite(before) and _finite(after) else None


def _set_rows(name: str, ratio: Any, cov: Any) -> list[dict[str, Any]]:
    """The MMD-ratio and coverage rows of one generation group (or of the pooled groups)."""
    return [
        _row(
            f"generation ({name}): MMD-CD / train-split MMD-CD",
            ratio,
            f"<= {MMD_TO_TRAIN_RATIO}",
            _at_most(ratio, MMD_TO_TRAIN_RATIO),
        ),
        _row(f"generation ({name}): COV-CD", cov, f">= {COVERAGE}", _at_least(cov, COVERAGE)),
    ]


def target_rows(results: dict[str, Any]) -> list[dict[str, Any]]:
    """One row per target: ``measure``, ``value`` (a number, or ``[before, after]`` for
    the extreme edit), ``target`` (text) and ``met`` (bool, or None when not measured).
    Sections missing from ``results`` give no rows."""
    rows: list[dict[str, Any]] = []
    summary = results.get("refine", {}).get("summary", {})
    labels = (
        ("t100_plausible_kept", "refine (the default: plausible parts held, centres of the rest)"),
        ("t100_positions_held", "refine keep=positions (every part re-drawn, centres held)"),
        ("t100", "free refine (keep=none)"),
    )
    for key, label in labels:
        refine = summary.get(key)
        if refine is not None:
            rows.append(
                _row(
                    f"{label} t=100 of unedited shapes: mean IoU to the reconstruction",
                    refine["iou_mean"],
                    f">= {REFINE_IOU}",
                    _at_least(refine["iou_mean"], REFINE_IOU),
                )
            )
    generation = results.get("generation")
    if generation is not None:
        share = generation["summary"]["well_formed_fraction"]
        rows.append(
            _row(
                f"generated shapes with >= {MIN_VALID_PARTS} parts and one component holding "
                f">= {LARGEST_COMPONENT_SHARE:.0%} of the area",
                share,
                f">= {WELL_FORMED_SHARE}",
                _at_least(share, WELL_FORMED_SHARE),
            )
        )
        scored = list(generation["groups"].items())
        if generation.get("pooled") is not None:
            scored.append(("all categories pooled", generation["pooled"]))
        for name, group in scored:
            rows += _set_rows(name, group["mmd_ratio_to_train"], group["generated"]["cov_cd"])
    extreme = results.get("extreme_edit", {}).get("mean")
    if extreme is not None:
        edited, refined = extreme["edited"], extreme["refined"]
        for key, measure, lower_is_better in (
            ("components", "extreme edit: connected components", True),
            ("stray_area_fraction", "extreme edit: area outside the largest component", True),
            ("iou_to_unstretched", "extreme edit: IoU to the un-stretched shape", False),
        ):
            before, after = edited.get(key), refined.get(key)
            met = _falls(before, after) if lower_is_better else _falls(after, before)
            rows.append(_row(measure, [before, after], "falls" if lower_is_better else "rises", met))
    completion = results.get("completion", {}).get("summary")
    if completion is not None:
        share = completion["legs_fraction"]
        rows.append(
            _row(
                "completion of chairs kept to seat + back: tries adding a part below the seat",
                share,
                f">= {LEG_TRIES_SHARE} (3 of 4)",
                _at_least(share, LEG_TRIES_SHARE),
            )
        )
    return rows
