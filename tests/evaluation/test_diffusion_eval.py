"""The diffusion evaluation: set metrics, completion geometry, and a tiny end-to-end run
(random tiny diffusion model, box proxy decoder, two real-looking shapes per split)."""

from __future__ import annotations

import json

import attrs
import numpy as np
import pytest

from splice_apps.evaluation.decoded_shapes import ShapeDecoder, mesh_fragments
from splice_apps.evaluation.diffusion_eval import (
    completion_try,
    evaluate_diffusion,
    json_ready,
    load_real_shapes,
    markdown_section,
    pooled_scores,
    run_diffusion_evaluation,
    seat_bottom,
    vertical_half_extent,
)
from splice_apps.evaluation.diffusion_setup import DiffusionEvalConfig, completion_keep
from splice_apps.evaluation.set_metrics import expected_mmd_of_draws, mmd_cov_cd, one_nna, set_scores
from splice_backends.proxy import GaussianBoxBackend
from splice_core.gaussian import Gaussian
from splice_core.part import Part
from splice_core.shape import PartShape
from tests.diffusion.diffusion_helpers import LATENT, random_tiny_model
from tests.tiny_models import tiny_model

#: Small enough for a test: 3 shapes per group, 16³ decodes, 256 points per cloud.
TINY = DiffusionEvalConfig(n_generate=3, resolution=16, n_points=256, steps=10, n_extreme=1, frame_size=48)


@pytest.fixture(autouse=True)
def _one_thread(one_torch_thread):
    """Tiny networks on one thread (see the root conftest)."""


@pytest.fixture(scope="module")
def tiny_data(tmp_path_factory):
    """A prepared cache whose procedural chair and table count as real (source ``fixture``),
    in both splits, voxelised for the tiny encoder (8³)."""
    from splice_neural.data.prepare import prepare_dataset
    from splice_neural.data.sources import procedural_items

    out = tmp_path_factory.mktemp("diffusion_eval_data")
    items = []
    for split, seed in (("test", 100_000), ("train", 200_000)):
        found = procedural_items(1, categories=["chair", "table"], seed=seed, split=split)
        items += [attrs.evolve(i, key=i.key.replace("procedural", "fixture"), source="fixture") for i in found]
    prepare_dataset(items, out, voxel_resolution=8, occupancy_resolution=24, n_surface=1024, progress=False)
    return out


@pytest.fixture(scope="module")
def real(tiny_data):
    encoder = tiny_model(seed=0)
    return load_real_shapes(tiny_data, "test", encoder), load_real_shapes(tiny_data, "train", encoder)


def _ellipsoids(n: int, axes_low: np.ndarray, axes_high: np.ndarray, seed: int) -> list[np.ndarray]:
    """``n`` clouds of 128 points on random ellipsoids with semi-axes drawn in [low, high]."""
    rng = np.random.default_rng(seed)
    clouds = []
    for _ in range(n):
        directions = rng.standard_normal((128, 3))
        directions /= np.linalg.norm(directions, axis=1, keepdims=True)
        clouds.append(directions * rng.uniform(axes_low, axes_high))
    return clouds


def _without_timings(results: dict) -> str:
    return json.dumps(json_ready({k: v for k, v in results.items() if k != "seconds"}), sort_keys=True)


# --- set metrics ---------------------------------------------------------------------------


def test_one_nna_is_half_for_one_distribution_and_one_for_two_far_apart() -> None:
    low, high = np.array([0.3, 0.3, 0.3]), np.array([1.0, 1.0, 1.0])
    a, b = _ellipsoids(16, low, high, seed=1), _ellipsoids(16, low, high, seed=2)
    assert 0.3 <= one_nna(a, b) <= 0.7
    discs = _ellipsoids(8, np.array([1.0, 1.0, 0.01]), np.array([1.0, 1.0, 0.02]), seed=3)
    rods = _ellipsoids(8, np.array([1.0, 0.02, 0.02]), np.array([1.0, 0.04, 0.04]), seed=4)
    assert one_nna(discs, rods) == 1.0
    # exact copies: every cloud's nearest other cloud is its twin in the other set
    assert one_nna(a, a) == 0.0


def test_mmd_of_identical_sets_is_zero_and_every_reference_is_covered() -> None:
    clouds = _ellipsoids(6, np.array([0.2, 0.5, 0.5]), np.array([1.0, 1.0, 1.0]), seed=5)
    scores = mmd_cov_cd(clouds, clouds)
    assert scores["mmd_cd_x1000"] == 0.0 and scores["cov_cd"] == 1.0
    both = set_scores(clouds[:4], clouds)
    assert both["mmd_cd_x1000"] > 0 and 0 < both["cov_cd"] <= 4 / 6 and 0 <= both["one_nna_cd"] <= 1
    empty = set_scores([], clouds)
    assert np.isnan(empty["mmd_cd_x1000"]) and empty["samples"] == 0


def test_expected_mmd_of_draws_matches_every_draw_enumerated() -> None:
    import itertools

    cross = np.random.default_rng(3).uniform(0.5, 3.0, size=(4, 3))  # pool of 4, 3 references
    for draws in (1, 2, 3):
        picks = list(itertools.product(range(4), repeat=draws))  # every ordered draw, equally likely
        brute = np.mean([cross[list(pick)].min(axis=0).mean() for pick in picks])
        assert expected_mmd_of_draws(cross, draws) == pytest.approx(brute, rel=1e-12)
    assert expected_mmd_of_draws(cross, 1) == pytest.approx(cross.mean())  # one draw: the pool's mean
    # Many draws: almost surely the nearest pool shape is drawn, so the MMD of the whole pool.
    assert expected_mmd_of_draws(cross, 400) == pytest.approx(cross.min(axis=0).mean(), rel=1e-9)
    with pytest.raises(ValueError, match="draws"):
        expected_mmd_of_draws(cross, 0)


# --- completion geometry and mesh fragments ------------------------------------------------


def _part(center, radii, label=None, rotation=None) -> Part:
    g = Gaussian(
        center=np.asarray(center, float),
        radii=np.asarray(radii, float),
        rotation=np.eye(3) if rotation is None else rotation,
    )
    return Part(z=np.zeros(LATENT, np.float32), g=g, label=label)


def test_pooled_scores_are_the_set_scores_of_all_groups_together() -> None:
    rng = np.random.default_rng(4)
    chairs = _ellipsoids(3, np.array([0.8, 0.2, 0.2]), np.array([1.0, 0.4, 0.4]), seed=1)
    tables = _ellipsoids(3, np.array([1.0, 0.8, 0.1]), np.array([1.0, 1.0, 0.3]), seed=2)
    clouds = {
        "generated": chairs[:2] + tables[:2],
        "train": chairs[1:] + tables[1:],
        "autoencoded_train": chairs[1:] + tables[1:],
        "references": [chairs[0] + rng.normal(0, 0.01, chairs[0].shape), tables[2]],
    }
    pooled = pooled_scores(clouds)
    expected = set_scores(clouds["generated"], clouds["references"])
    assert pooled["generated"] == expected
    assert pooled["generated"]["samples"] == 4 and pooled["generated"]["references"] == 2
    train = pooled["train_reference"]["mmd_cd_x1000"]
    assert pooled["mmd_ratio_to_train"] == pytest.approx(expected["mmd_cd_x1000"] / train)
    assert pooled["mmd_ratio_to_autoencoded_train"] == pytest.approx(pooled["mmd_ratio_to_train"])
    # a reference's nearest sample may come from another group: the table reference is
    # the train picks' own cloud, so its distance there is 0
    assert pooled_scores({**clouds, "references": [tables[2]]})["train_reference"]["mmd_cd_x1000"] == 0.0
    assert pooled_scores(clouds, encoded_train=False)["autoencoded_train_reference"] is None


def test_completion_counts_parts_below_the_seat_and_inside_the_box() -> None:
    seat = _part([0.0, 0.0, 0.0], [0.2, 0.02, 0.2], "seat_single_surface")
    back = _part([0.0, 0.25, -0.2], [0.2, 0.2, 0.02], "back_support")
    leg = _part([0.1, -0.2, 0.1], [0.02, 0.1, 0.02], "leg")
    chair = PartShape(parts=[back, seat, leg, _part([0.0, -0.3, 0.0], [0.1, 0.02, 0.1], "chair_base")])
    assert completion_keep(chair) == (0, 1)
    assert completion_keep(PartShape(parts=[seat, leg])) is None  # no back
    assert completion_keep(PartShape(parts=[seat, back])) is None  # nothing to add
    # y is up: the seat's lowest point is its centre minus 1.75 sigma of its y radius
    assert seat_bottom(chair, (0, 1)) == pytest.approx(-1.75 * 0.02)
    quarter_turn_about_x = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    tilted = PartShape(parts=[_part([0.0, 0.0, 0.0], [0.2, 0.02, 0.3], "seat", quarter_turn_about_x)])
    assert vertical_half_extent(tilted, 0) == pytest.approx(1.75 * 0.3)  # the third axis now points along y
    completed = PartShape(
        parts=[back, seat, leg, _part([0.0, 0.4, 0.0], [0.05] * 3), _part([0.0, 0.0, 0.9], [0.05] * 3)]
    )
    row = completion_try(completed, n_kept=2, bottom=seat_bottom(chair, (0, 1)))
    assert row == {
        "added": 3,
        "added_any": True,
        "below_seat": 1,
        "legs": True,
        "in_box_fraction": pytest.approx(2 / 3),
    }
    nothing = completion_try(PartShape(parts=[back, seat]), n_kept=2, bottom=0.0)
    assert nothing["added"] == 0 and not nothing["legs"] and np.isnan(nothing["in_box_fraction"])


def test_mesh_fragments_of_two_separate_boxes() -> None:
    import trimesh

    big = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    small = trimesh.creation.box(extents=(0.5, 0.5, 0.5))
    small.apply_translation((3.0, 0.0, 0.0))
    fragments = mesh_fragments(trimesh.util.concatenate([big, small]))
    assert fragments["components"] == 2
    assert fragments["largest_area_fraction"] == pytest.approx(6.0 / 7.5)
    assert mesh_fragments(trimesh.Trimesh())["components"] == 0


# --- end to end ----------------------------------------------------------------------------


def _check_ranges(results: dict) -> None:
    def fraction(value) -> bool:
        return value is None or np.isnan(value) or 0.0 <= value <= 1.0

    for group in results["generation"]["groups"].values():
        structure = group["structure"]
        assert structure["shapes"] == TINY.n_generate
        assert fraction(structure["well_formed_fraction"]) and fraction(structure["largest_area_fraction_mean"])
        assert fraction(structure["pierced_fraction"]) and fraction(structure["crowded_fraction"])
        for key in ("generated", "train_reference", "autoencoded_train_reference", "autoencoded_reference"):
            scores = group[key]
            assert set(scores) >= {"mmd_cd_x1000", "cov_cd", "one_nna_cd", "samples", "references"}
            assert fraction(scores["cov_cd"]) and fraction(scores["one_nna_cd"])
        memoriser = group["memoriser_reference"]
        assert memoriser["draws"] == TINY.n_generate and memoriser["pool"] >= 1
        if group["generated"]["references"]:
            assert memoriser["ground_truth_mmd_cd_x1000"] > 0 and memoriser["autoencoded_mmd_cd_x1000"] > 0
            assert group["mmd_ratio_memoriser_to_train"] == pytest.approx(
                memoriser["autoencoded_mmd_cd_x1000"] / group["train_reference"]["mmd_cd_x1000"]
            )
        for row in group["rows"]:
            assert row["valid_parts"] >= 1 and fraction(row["largest_area_fraction"])
            assert row["piercings"] >= 0 and row["coincident_pairs"] >= 0
    refine = results["refine"]
    assert refine["shapes"] >= 1 and set(refine["summary"]) == {
        "t100",
        "t10",
        "t100_plausible_kept",
        "t100_positions_held",
        "t100_poses_held",
    }
    for summary in refine["summary"].values():
        assert 0.0 <= summary["iou_min"] <= summary["iou_mean"] <= 1.0 and fraction(summary["at_target_fraction"])
    extreme = results["extreme_edit"]["mean"]
    assert fraction(extreme["edited"]["iou_to_unstretched"]) and fraction(extreme["refined"]["iou_to_unstretched"])
    assert extreme["original"]["components"] >= 1
    completion = results["completion"]
    assert completion["summary"]["chairs"] == 1 and completion["summary"]["tries"] == TINY.completion_tries
    assert fraction(completion["summary"]["legs_fraction"]) and fraction(completion["summary"]["adds_parts_fraction"])
    assert len(completion["rows"][0]["tries"]) == TINY.completion_tries


def test_unconditional_evaluation_is_in_range_and_deterministic(real) -> None:
    test, train = real
    model = random_tiny_model(max_parts=16)
    first = evaluate_diffusion(model, ShapeDecoder(GaussianBoxBackend(), TINY.resolution), test, train, TINY)
    assert set(first["generation"]["groups"]) == {"all"}
    assert first["generation"]["pooled"] is None  # one group: nothing to pool
    assert first["generation"]["groups"]["all"]["generated"]["references"] == 2
    _check_ranges(first)
    again = evaluate_diffusion(model, ShapeDecoder(GaussianBoxBackend(), TINY.resolution), test, train, TINY)
    assert _without_timings(first) == _without_timings(again)
    text = markdown_section(first)
    for target in (
        ">= 0.8",
        ">= 0.9",
        "<= 1.5",
        ">= 0.5",
        "3 of 4",
        "1-NNA-CD",
        "| refine (the default: plausible parts held, centres of the rest) t=100",
        "| refine keep=positions",
        "| free refine",
        "expected, ",
        "a part through a flat one",
        "parts drawn twice",
    ):
        assert target in text


def test_no_real_shapes_gives_unmeasured_rows_not_errors() -> None:
    model = random_tiny_model(max_parts=16)
    results = evaluate_diffusion(model, ShapeDecoder(GaussianBoxBackend(), TINY.resolution), [], [], TINY)
    assert results["refine"]["shapes"] == 0 and results["completion"]["summary"]["chairs"] == 0
    assert np.isnan(results["generation"]["groups"]["all"]["generated"]["mmd_cd_x1000"])
    assert "| generation (all): COV-CD | — | >= 0.5 | — |" in markdown_section(results)


def test_a_conditioned_model_is_scored_per_category(tiny_data, real, tmp_path) -> None:
    test, train = real
    model = random_tiny_model(max_parts=16, categories=("chair", "table", "lamp"))
    paths = run_diffusion_evaluation(tmp_path / "out", model, GaussianBoxBackend(), tiny_data, tiny_model(seed=0), TINY)
    results = json.loads(paths["json"].read_text(), parse_constant=_no_nan)
    assert set(results["generation"]["groups"]) == {"chair", "table"}  # lamp has no real test shape
    assert results["generation"]["groups"]["chair"]["generated"]["references"] == 1
    assert results["model"]["categories"] == ["chair", "table", "lamp"]
    _check_ranges(results)
    pooled = results["generation"]["pooled"]
    assert pooled["generated"]["samples"] == sum(
        g["generated"]["samples"] for g in results["generation"]["groups"].values()
    )
    assert pooled["generated"]["references"] == 2 and pooled["train_reference"]["samples"] >= 2
    assert "| generation (all categories pooled): MMD-CD / train-split MMD-CD |" in paths["markdown"].read_text()
    assert "![generated, completed and refined shapes](diffusion.png)" in paths["markdown"].read_text()
    from PIL import Image

    with Image.open(paths["picture"]) as image:
        assert image.width >= 6 * TINY.frame_size and image.height >= 3 * TINY.frame_size


def _no_nan(name: str) -> None:
    raise AssertionError(f"diffusion.json holds {name}, not strict JSON")


def test_eval_cli_with_a_diffusion_checkpoint(tiny_data, tmp_path, capsys) -> None:
    from splice_apps.cli.main import main
    from splice_neural.diffusion import save_diffusion
    from splice_neural.model.checkpoint import save_checkpoint

    decoder = tiny_model(seed=0)
    save_checkpoint(decoder, decoder.config, tmp_path / "decoder")
    save_diffusion(random_tiny_model(max_parts=16), tmp_path / "diffusion")
    argv = ["eval", "--data", str(tiny_data), "--diffusion", str(tmp_path / "diffusion")]
    assert main(argv) == 2  # no --out
    assert "--out" in capsys.readouterr().err
    argv += ["--checkpoint", str(tmp_path / "decoder"), "--out", str(tmp_path / "out")]
    assert main(argv + ["--n-generate", "2", "--resolution", "12", "--seed", "3"]) == 0
    results = json.loads((tmp_path / "out" / "diffusion.json").read_text(), parse_constant=_no_nan)
    assert results["config"]["seed"] == 3 and results["resolution"] == 12
    assert results["generation"]["groups"]["all"]["structure"]["shapes"] == 2
    # splice generate's check, here with the tiny decoder (the bundled fast one reads other codes)
    assert results["generation_tries"] == 4
    assert all(1 <= row["draws"] <= 4 for row in results["generation"]["groups"]["all"]["rows"])
    assert "drawn up to 4 times" in (tmp_path / "out" / "diffusion.md").read_text()
    assert main(argv + ["--n-generate", "2", "--resolution", "12", "--generation-tries", "1"]) == 0
    results = json.loads((tmp_path / "out" / "diffusion.json").read_text(), parse_constant=_no_nan)
    assert results["generation_tries"] == 1
    assert all(row["draws"] == 1 for row in results["generation"]["groups"]["all"]["rows"])
    assert main(argv + ["--generation-tries", "0"]) == 2
    assert (tmp_path / "out" / "diffusion.md").read_text().startswith("## Diffusion")
    assert (tmp_path / "out" / "diffusion.png").stat().st_size > 0


def test_the_refine_row_called_default_holds_what_the_refine_op_holds_by_default() -> None:
    from splice_apps.evaluation.diffusion_setup import DEFAULT_REFINE_HOLD, DEFAULT_REFINE_PLAUSIBLE
    from splice_ops.refine import KEEP_PLAUSIBLE, RefineOp

    assert RefineOp.from_params({}).keep == KEEP_PLAUSIBLE
    # keep=plausible holds the plausible parts whole and the centres of the rest
    assert DEFAULT_REFINE_HOLD == ("center",) and DEFAULT_REFINE_PLAUSIBLE


def test_a_memoised_check_asks_once_per_distinct_shape() -> None:
    from splice_apps.evaluation.decoded_shapes import MemoisedCheck
    from splice_core.samples import sample_shape

    asked = []
    check = MemoisedCheck(lambda shape: asked.append(shape) or len(asked) == 1)
    chair = sample_shape("chair")
    assert check(chair) and check(chair.with_metadata(name="same parts"))  # the first answer, kept
    moved = chair.replace_parts({0: chair.parts[0].with_pose(chair.parts[1].g)})
    assert not check(moved)
    assert len(asked) == 2
