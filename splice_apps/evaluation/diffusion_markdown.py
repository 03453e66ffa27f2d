"""The diffusion evaluation as a markdown section: the issue's targets first, then one
table per measurement.

Reads the dictionary of :func:`splice_apps.evaluation.diffusion_eval.evaluate_diffusion`
(in memory, with NaN, or loaded back from ``diffusion.json``, with None).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from splice_apps.evaluation.diffusion_targets import (
    LARGEST_COMPONENT_SHARE,
    MIN_VALID_PARTS,
    REFINE_IOU,
    target_rows,
)


def _fmt(value: Any, digits: int = 3) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    if isinstance(value, list | tuple):
        return " → ".join(_fmt(v, digits) for v in value)
    return str(value)


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return lines + ["| " + " | ".join(_fmt(v) for v in row) + " |" for row in rows] + [""]


def _targets(results: dict[str, Any]) -> list[str]:
    rows = [
        (r["measure"], r["value"], r["target"], "—" if r["met"] is None else r["met"]) for r in target_rows(results)
    ]
    return ["### Targets (issue 15)", ""] + _table(("measure", "value", "target", "met"), rows)


def _generation(generation: dict[str, Any]) -> list[str]:
    lines = [
        "### Generation",
        "",
        f"Well formed: >= {MIN_VALID_PARTS} valid parts and >= {LARGEST_COMPONENT_SHARE:.0%} of the mesh area in "
        "its largest connected component. A part through a flat one: the share of shapes with a bar "
        "standing up through a seat or top (splice_neural.diffusion.piercing; well formed does not see it, "
        "the generation's check refuses it). Parts drawn twice: the share of shapes with more than one pair of "
        "near-identical parts on top of each other (splice_neural.diffusion.coincident; the check refuses them too).",
        "",
    ]
    structure = [
        (
            name,
            g["structure"]["shapes"],
            g["structure"]["well_formed_fraction"],
            g["structure"]["at_least_min_parts_fraction"],
            g["structure"]["valid_parts_mean"],
            g["structure"]["components_mean"],
            g["structure"]["largest_area_fraction_mean"],
            g["generated"].get("empty"),
            g["structure"].get("pierced_fraction"),
            g["structure"].get("crowded_fraction"),
            g["structure"].get("draws_mean", 1.0),
        )
        for name, g in generation["groups"].items()
    ]
    lines += _table(
        (
            "group",
            "shapes",
            "well formed",
            f">= {MIN_VALID_PARTS} parts",
            "valid parts",
            "components",
            "largest component area",
            "empty meshes",
            "a part through a flat one",
            "parts drawn twice",
            "draws per shape",
        ),
        structure,
    )
    lines += [
        "Set metrics against the group's real test shapes (ground-truth surface samples; CD ×1000 on clouds "
        "normalised each to a unit largest side). The real train split is what a perfect generator would "
        "score; the autoencoded train split is what it would score through this decoder (the same shapes, "
        "encoded and decoded, as generated shapes are); the autoencoded test shapes are the decoder's floor. "
        "The expected rows are what a generator that only repeats training shapes would score on average: "
        "as many draws as generated shapes, at random with replacement from the whole train split of the group "
        "(the train-split row scores distinct shapes, so it sits below that). "
        "All categories pooled: every group's generated shapes and train picks together against every group's "
        "test shapes, as generation was first measured with one unconditional model. "
        "1-NNA: 0.5 is indistinguishable.",
        "",
    ]
    sets = []
    for name, g in generation["groups"].items():
        sets += _set_rows(name, g)
        sets.append((name, "generated MMD / train MMD", None, None, g["mmd_ratio_to_train"], None, None))
        if g.get("mmd_ratio_to_autoencoded_train") is not None:
            ratio = g["mmd_ratio_to_autoencoded_train"]
            sets.append((name, "generated MMD / autoencoded train MMD", None, None, ratio, None, None))
        memoriser = g.get("memoriser_reference")
        if memoriser is not None and memoriser["ground_truth_mmd_cd_x1000"] is not None:
            draws, pool = memoriser["draws"], memoriser["pool"]
            label = f"expected, {draws} draws from the {pool} train shapes"
            sets.append((name, label, draws, None, memoriser["ground_truth_mmd_cd_x1000"], None, None))
            if memoriser["autoencoded_mmd_cd_x1000"] is not None:
                sets.append(
                    (name, f"{label}, autoencoded", draws, None, memoriser["autoencoded_mmd_cd_x1000"], None, None)
                )
                ratio = g["mmd_ratio_memoriser_to_train"]
                sets.append((name, "autoencoded draws' expected MMD / train MMD", None, None, ratio, None, None))
    pooled = generation.get("pooled")
    if pooled is not None:
        name = "all categories pooled"
        sets += _set_rows(name, pooled)
        sets.append((name, "generated MMD / train MMD", None, None, pooled["mmd_ratio_to_train"], None, None))
    return lines + _table(("group", "set", "clouds", "references", "MMD-CD", "COV-CD", "1-NNA-CD"), sets)


#: The set rows of a generation group: (label, key of its scores).
SET_ROWS = (
    ("generated", "generated"),
    ("real train split", "train_reference"),
    ("autoencoded train split", "autoencoded_train_reference"),
    ("autoencoded test shapes", "autoencoded_reference"),
)


def _set_rows(name: str, group: dict[str, Any]) -> list[tuple]:
    """Table rows of the set scores ``group`` holds, in :data:`SET_ROWS` order."""
    rows = []
    for label, key in SET_ROWS:
        s = group.get(key)
        if s is not None:
            rows.append((name, label, s["samples"], s["references"], s["mmd_cd_x1000"], s["cov_cd"], s["one_nna_cd"]))
    return rows


def _draws(results: dict[str, Any]) -> str:
    tries = results.get("generation_tries", 1)
    if tries <= 1:
        return "every generated shape is the model's first draw"
    return (
        f"a generated shape is drawn up to {tries} times until the well-formedness check passes it (splice generate's)"
    )


def _held_label(key: str) -> str:
    if key.endswith("_plausible_kept"):
        return "plausible parts held, centres of the rest (keep=plausible, refine's default)"
    if key.endswith("_positions_held"):
        return "every centre held (keep=positions)"
    if key.endswith("_poses_held"):
        return "every pose held (keep=poses)"
    return "nothing held (keep=none)"


def _refine(refine: dict[str, Any]) -> list[str]:
    rows = [
        (
            key[1:].split("_")[0],
            _held_label(key),
            refine["shapes"],
            s["iou_mean"],
            s["iou_min"],
            s["at_target_fraction"],
        )
        for key, s in refine["summary"].items()
    ]
    return [
        "### Refine of unedited shapes",
        "",
        "IoU of the decoded refined shape to the decoded reconstruction.",
        "",
    ] + _table(("t", "held", "shapes", "mean IoU", "min IoU", f"share with IoU >= {REFINE_IOU}"), rows)


def _extreme(extreme: dict[str, Any]) -> list[str]:
    mean = extreme["mean"]
    rows = [
        (
            name,
            mean[name].get("components"),
            mean[name].get("stray_area_fraction"),
            mean[name].get("iou_to_unstretched"),
        )
        for name in ("original", "edited", "refined")
        if mean.get(name)
    ]
    return [
        "### Extreme-edit repair",
        "",
        f"{extreme['shapes']} real test shapes: part centres stretched ×{extreme['stretch']} along x, parts "
        f"squashed ×{extreme['squash']} in y and z, then refined at t={extreme['t']} as refine does by default "
        "(plausible parts held, centres of the rest). "
        "Means over shapes.",
        "",
    ] + _table(("state", "connected components", "area outside the largest", "IoU to the un-stretched shape"), rows)


def _completion(completion: dict[str, Any]) -> list[str]:
    s = completion["summary"]
    lines = [
        "### Completion",
        "",
        "Real test chairs kept to their seat and back parts, then completed; a leg is an added part whose "
        "centre lies below the bottom of the seat (y up).",
        "",
    ]
    lines += _table(
        (
            "chairs",
            "tries",
            "tries adding parts",
            "parts added (mean)",
            "tries adding legs",
            "chairs with legs in >= 3 of 4",
            "added centres inside the box",
        ),
        [
            (
                s["chairs"],
                s["tries"],
                s["adds_parts_fraction"],
                s["added_mean"],
                s["legs_fraction"],
                s["chairs_with_legs_in_3_of_4"],
                s["added_in_box_fraction"],
            )
        ],
    )
    per_chair = [
        (r["name"], r["kept"], r["removed"], ", ".join(str(t["added"]) for t in r["tries"]), r["tries_with_legs"])
        for r in completion["rows"]
    ]
    if per_chair:
        lines += _table(("chair", "kept", "removed", "parts added per try", "tries with legs"), per_chair)
    return lines


def markdown_section(results: dict[str, Any], picture: str | None = None, heading: str = "## Diffusion") -> str:
    """The results as markdown: a targets table, then generation, refine, extreme edit and
    completion tables, and the picture when ``picture`` (a relative path) is given.
    Sections missing from ``results`` are left out."""
    model = results.get("model", {})
    categories = ", ".join(model.get("categories") or []) or "none (unconditional)"
    lines = [
        heading,
        "",
        f"Diffusion model {results.get('source') or '(unnamed)'}: prediction `{model.get('prediction', '?')}`, "
        f"categories {categories}; decoded at {results.get('resolution', '?')}³; "
        f"{results.get('real_test_shapes', '?')} real test and {results.get('real_train_shapes', '?')} real train "
        f"shapes; seed {results.get('config', {}).get('seed', '?')}; guidance of generation "
        f"{results.get('config', {}).get('generation_guidance', 1.0)} and of completion "
        f"{results.get('config', {}).get('completion_guidance', 1.0)} (1 = none); {_draws(results)}.",
        "",
    ]
    lines += _targets(results)
    for key, render in (
        ("generation", _generation),
        ("refine", _refine),
        ("extreme_edit", _extreme),
        ("completion", _completion),
    ):
        if results.get(key) is not None:
            lines += render(results[key])
    if picture:
        lines += [f"![generated, completed and refined shapes]({picture})", ""]
    return "\n".join(lines)
