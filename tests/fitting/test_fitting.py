"""Fitting part codes to an imported shape: the loss falls, the shape gets closer, runs repeat."""

import json

import numpy as np
import pytest
import torch

from splice_backends.eager import EagerBackend
from splice_core.errors import InvalidValueError
from splice_neural.encoding import encode_record
from splice_neural.fidelity import evaluate_shape
from splice_neural.fitting import FitConfig, fit_shape
from tests.box_records import box_record, translation
from tests.tiny_models import TINY_MODEL, tiny_model


def _stool(seat=(0.5, 0.08, 0.45), post=0.4, distance_grids=False):
    seat_box = ("seat", seat, np.eye(4))
    post_box = ("post", (0.08, post, 0.08), translation((0.0, -(seat[1] + post) / 2, 0.0)))
    return box_record([seat_box, post_box], distance_grids=distance_grids)


@pytest.fixture(scope="module")
def two_part_record():
    return _stool(seat=(0.55, 0.1, 0.3), post=0.35)


@pytest.fixture(scope="module")
def trained_model(two_part_record, tmp_path_factory):
    """A tiny network trained briefly on stools of other proportions, so its codes matter."""
    from splice_neural.model.config import ModelConfig
    from splice_neural.train.config import TrainConfig
    from splice_neural.train.trainer import Trainer

    records = [_stool(seat=(0.4 + 0.1 * k, 0.06, 0.4), post=0.3 + 0.05 * k) for k in range(3)]
    config = TrainConfig(
        model=ModelConfig(**TINY_MODEL),
        batch_shapes=3,
        n_uniform=256,
        n_surface=256,
        progress=False,
        val_shapes=0,
        checkpoint_every_minutes=0,
        minutes=1000.0,
        max_steps=400,
        lr=3e-3,
        lr_warmup_steps=0,
        num_threads=1,
    )
    trainer = Trainer(config, records, [], tmp_path_factory.mktemp("fit-train"))
    trainer.run()
    return trainer.model.eval()


def _fit(record, model, steps=40, **overrides):
    shape = encode_record(model, record)
    settings = {
        "seconds": 600.0,
        "max_steps": steps,
        "points": 1024,
        "lr": 3e-2,
        "bf16": False,
        "judge": "loss",  # the optimiser's own tests; the mesh judge has its own below
        **overrides,
    }
    config = FitConfig(**settings)
    return model, shape, fit_shape(model, shape, record, config)


def test_fitting_lowers_the_loss_and_raises_iou(trained_model):
    # Fitted to the sub-voxel surface (what an import fits to) and judged against it:
    # 0.28 -> 0.40 on an AVX2 CPU. The voxel truth is fat by up to half a cell, so
    # against it this tiny network's IoU moves by a few hundredths either way,
    # depending on the CPU's float rounding; it is no test of the optimiser.
    record = _stool(seat=(0.55, 0.1, 0.3), post=0.35, distance_grids=True)
    model, shape, result = _fit(record, trained_model, steps=60)
    assert result.steps == 60 and result.stopped == "steps"
    assert result.final_loss < result.initial_loss
    backend = EagerBackend(model, device="cpu")
    before = evaluate_shape(backend, shape, record, resolution=32, edits=(), truth="surface")
    after = evaluate_shape(backend, result.shape, record, resolution=32, edits=(), truth="surface")
    assert after["iou"] > before["iou"] + 0.05, (before, after)
    # the network itself is left as it was, and labels and poses are kept
    assert all(p.requires_grad for p in model.parameters())
    assert result.shape.labels == shape.labels
    assert all(np.array_equal(a.g.center, b.g.center) for a, b in zip(shape.parts, result.shape.parts, strict=True))
    meta = result.shape.metadata
    assert (
        int(meta["fit_steps"]) == 60 and meta["fit_stopped"] == "steps" and float(meta["fit_budget_seconds"]) == 600.0
    )


def test_fitting_is_deterministic_for_a_seed(two_part_record, trained_model):
    _, _, a = _fit(two_part_record, trained_model, steps=15)
    _, _, b = _fit(two_part_record, trained_model, steps=15)
    _, _, c = _fit(two_part_record, trained_model, steps=15, seed=1)
    for x, y in zip(a.shape.parts, b.shape.parts, strict=True):
        np.testing.assert_array_equal(x.z, y.z)
    assert any(not np.array_equal(x.z, y.z) for x, y in zip(a.shape.parts, c.shape.parts, strict=True))


def test_pose_corrections_stay_small_and_rotations_stay(two_part_record, trained_model):
    _, shape, result = _fit(two_part_record, trained_model, steps=30, fit_pose=True)
    for before, after in zip(shape.parts, result.shape.parts, strict=True):
        np.testing.assert_array_equal(before.g.rotation, after.g.rotation)
        assert np.linalg.norm(after.g.center - before.g.center) < 2 * before.g.radii.max()
        assert np.all(np.abs(np.log(after.g.radii / before.g.radii)) < 0.5)


def test_a_stalled_fit_stops_and_bad_budgets_are_refused(two_part_record, trained_model):
    _, _, result = _fit(two_part_record, trained_model, steps=0, lr=1e-9, stall_steps=5)  # no progress possible
    assert result.stopped == "stalled" and result.steps < 50
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(InvalidValueError, match="seconds"):
            FitConfig(seconds=bad)
    model = tiny_model(seed=5)
    shape = encode_record(model, two_part_record)
    with pytest.raises(InvalidValueError, match="parts"):
        fit_shape(model, type(shape)(parts=shape.parts[:1]), two_part_record)


def test_a_fit_that_does_not_help_on_held_out_points_gives_back_the_encoder_shape(two_part_record, trained_model):
    _, shape, result = _fit(two_part_record, trained_model, steps=1, lr=1e4)  # one step far off
    assert result.shape.metadata["fit_kept"] == "encoder"
    assert all(np.array_equal(a.z, b.z) for a, b in zip(shape.parts, result.shape.parts, strict=True))
    before, after = (float(x) for x in result.shape.metadata["fit_held_out_loss"].split(" -> "))
    assert after >= before
    _, _, good = _fit(two_part_record, trained_model, steps=60)
    assert good.shape.metadata["fit_kept"] == "fitted"


def test_moved_batches_move_the_part_and_its_targets(two_part_record, trained_model):
    from splice_neural.data.record_query import occupancy_at
    from splice_neural.fitting import POINT_POOL, _point_pool

    config = FitConfig(points=512, moved_share=0.5, seed=3)
    pool = _point_pool(two_part_record, config, torch.device("cpu"))
    moved = [batch for batch in pool if batch.moved is not None]
    assert len(moved) == round(0.5 * (POINT_POOL - 1)) and pool[-1].moved is None
    points, occupancy, point_part, (part, shift) = moved[0].points, moved[0].occupancy, moved[0].part, moved[0].moved
    assert np.isclose(float(shift.norm()), config.move_distance)
    transforms = np.tile(np.eye(4), (two_part_record.n_parts, 1, 1))
    transforms[part, :3, 3] = shift.numpy()
    expected, expected_part = occupancy_at(two_part_record, points[0].numpy(), transforms)
    assert np.array_equal(expected, occupancy[0].numpy() > 0.5)
    inside = occupancy[0].numpy() > 0.5
    assert np.array_equal(expected_part[inside], point_part[0].numpy()[inside])
    assert np.all(point_part[0].numpy()[~inside] == -1)
    _, _, result = _fit(two_part_record, trained_model, steps=30, moved_share=0.5)
    assert result.final_loss < result.initial_loss


def test_attention_guidance_keeps_each_part_attending_to_itself(two_part_record, trained_model):
    """With the guiding term, inside points attend more to their own part than without."""
    from splice_neural.fitting import _point_pool
    from splice_neural.train.losses import attention_guiding_loss

    batch = _point_pool(two_part_record, FitConfig(points=1024, seed=7), torch.device("cpu"))[-1]
    points, occupancy, point_part = batch.points, batch.occupancy, batch.part

    def guiding_loss(shape) -> float:
        z, g, valid = (torch.as_tensor(a)[None] for a in shape.to_padded())
        with torch.no_grad():
            _, attention = trained_model.decode(trained_model.embed(z.float(), g.float(), valid), valid, points)
        return float(attention_guiding_loss(attention, point_part, occupancy > 0.5))

    _, _, plain = _fit(two_part_record, trained_model, steps=40, attention_weight=0.0)
    _, _, guided = _fit(two_part_record, trained_model, steps=40, attention_weight=1.0)
    assert guiding_loss(guided.shape) < 0.9 * guiding_loss(plain.shape)  # 0.12 against 0.18 when written
    assert guided.final_loss < guided.initial_loss
    with pytest.raises(ValueError):
        FitConfig(attention_weight=-0.1)


def test_the_cosine_schedule_decays_every_rate_over_the_budget():
    from splice_neural.fitting import COSINE_FINAL, _budget_share, _set_cosine_rate

    z = torch.zeros(2, requires_grad=True)
    pose = torch.zeros(2, requires_grad=True)
    optimizer = torch.optim.Adam([{"params": [z], "lr": 0.03}, {"params": [pose], "lr": 0.003}])
    config = FitConfig(seconds=10.0, max_steps=100)
    assert _budget_share(config, 5.0, 10) == 0.5 and _budget_share(config, 1.0, 80) == 0.8
    assert _budget_share(config, 50.0, 0) == 1.0
    _set_cosine_rate(optimizer, 0.0)
    assert [g["lr"] for g in optimizer.param_groups] == pytest.approx([0.03, 0.003])
    _set_cosine_rate(optimizer, 0.5)
    assert optimizer.param_groups[0]["lr"] == pytest.approx(0.03 * (1 + COSINE_FINAL) / 2)
    _set_cosine_rate(optimizer, 1.0)
    assert [g["lr"] for g in optimizer.param_groups] == pytest.approx([0.03 * COSINE_FINAL, 0.003 * COSINE_FINAL])
    with pytest.raises(ValueError):
        FitConfig(lr_schedule="linear")


def test_a_cosine_fit_still_fits(two_part_record, trained_model):
    _, _, result = _fit(two_part_record, trained_model, steps=40, lr_schedule="cosine")
    assert result.final_loss < result.initial_loss and result.shape.metadata["fit_kept"] == "fitted"


def test_sub_voxel_targets_label_the_pool_by_the_distance_grids(two_part_record, trained_model):
    from splice_neural.data.record_query import occupancy_at
    from splice_neural.fitting import _point_pool

    record = _stool(seat=(0.55, 0.1, 0.3), post=0.35, distance_grids=True)
    config = FitConfig(points=512, moved_share=0.0, seed=4)
    batch = _point_pool(record, config, torch.device("cpu"), surface=True)[0]
    points, occupancy = batch.points, batch.occupancy
    expected, _ = occupancy_at(record, points[0].numpy(), use_distance=True)
    assert np.array_equal(expected, occupancy[0].numpy() > 0.5)
    voxel_labels, _ = occupancy_at(record, points[0].numpy())
    assert not np.array_equal(voxel_labels, expected)  # near-surface points tell the two apart
    _, _, result = _fit(record, trained_model, steps=20)  # "auto": the record has distance grids
    assert result.final_loss < result.initial_loss and result.shape.metadata["fit_targets"] == "surface"
    _, _, plain = _fit(two_part_record, trained_model, steps=1)  # "auto" without them: the voxels
    assert plain.shape.metadata["fit_targets"] == "voxels"
    _, _, forced = _fit(record, trained_model, steps=1, targets="voxels")
    assert forced.shape.metadata["fit_targets"] == "voxels"
    with pytest.raises(InvalidValueError, match="distance grids"):
        _fit(two_part_record, trained_model, steps=1, targets="surface")
    with pytest.raises(ValueError):
        FitConfig(targets="mesh")


def test_surface_sigma_sets_how_far_the_near_surface_points_stray(two_part_record):
    """A tighter jitter puts the pool's points closer to the surface (more inside points of thin parts)."""
    from splice_neural.fitting import _point_pool

    def outside_distance(sigma: float) -> float:
        config = FitConfig(points=2048, surface_share=1.0, moved_share=0.0, surface_sigma=sigma, seed=5)
        points = _point_pool(two_part_record, config, torch.device("cpu"))[0].points
        samples = two_part_record.surface_points[:: max(1, len(two_part_record.surface_points) // 2000)]
        gaps = np.linalg.norm(points[0].numpy()[:, None, :] - samples[None, :, :], axis=-1).min(axis=1)
        return float(np.median(gaps))

    assert outside_distance(0.005) < 0.5 * outside_distance(0.02)
    with pytest.raises(InvalidValueError, match="surface_sigma"):
        FitConfig(surface_sigma=0.0)


def test_per_part_points_reach_every_part_and_carry_exact_labels(two_part_record):
    from splice_neural.data.record_query import occupancy_at
    from splice_neural.fitting import _point_pool

    base = FitConfig(points=256, moved_share=0.0, seed=6)
    plain = _point_pool(two_part_record, base, torch.device("cpu"))[0]
    extra = _point_pool(
        two_part_record, FitConfig(points=256, moved_share=0.0, seed=6, per_part_points=40), torch.device("cpu")
    )[0]
    points, occupancy, point_part = extra.points, extra.occupancy, extra.part
    assert points.shape[1] == plain.points.shape[1] + 40 * two_part_record.n_parts
    added = points[0, -40 * two_part_record.n_parts :].numpy()
    expected, owner = occupancy_at(two_part_record, added)
    assert np.array_equal(expected, occupancy[0, -len(added) :].numpy() > 0.5)
    assert np.array_equal(np.where(expected, owner, -1), point_part[0, -len(added) :].numpy())
    for part in range(two_part_record.n_parts):  # each part's block lies on that part's surface
        block = added[40 * part : 40 * (part + 1)]
        samples = two_part_record.surface_points[two_part_record.surface_part == part]
        gaps = np.linalg.norm(block[:, None, :] - samples[None, :, :], axis=-1).min(axis=1)
        assert np.median(gaps) < 0.02


def test_surface_weight_adds_the_shapes_own_surface_samples_moved_with_their_part(two_part_record, trained_model):
    from splice_neural.data.record_query import transformed_samples
    from splice_neural.fitting import SURFACE_POINTS, _point_pool

    off = FitConfig(points=256, moved_share=0.5, seed=8, surface_weight=0.0)
    assert all(batch.surface is None for batch in _point_pool(two_part_record, off, torch.device("cpu")))
    config = FitConfig(points=256, moved_share=0.5, seed=8, surface_weight=0.1)
    moved = next(batch for batch in _point_pool(two_part_record, config, torch.device("cpu")) if batch.moved)
    assert moved.surface.shape == (1, SURFACE_POINTS, 3)
    part, shift = moved.moved
    transforms = np.tile(np.eye(4), (two_part_record.n_parts, 1, 1))
    transforms[part, :3, 3] = shift.numpy()
    truth = transformed_samples(two_part_record, transforms)
    gaps = np.linalg.norm(moved.surface[0].numpy()[:, None, :] - truth[None], axis=-1).min(axis=1)
    assert gaps.max() < 1e-5  # every point is one of the moved shape's own samples
    _, _, result = _fit(two_part_record, trained_model, steps=20, surface_weight=0.1)
    assert result.final_loss < result.initial_loss
    assert json.loads(result.shape.metadata["fit_config"])["surface_weight"] == 0.1
    with pytest.raises(InvalidValueError, match="surface_weight"):
        FitConfig(surface_weight=-1.0)


def test_the_mesh_judge_refuses_a_fit_that_moves_the_mesh_off_the_surface(two_part_record, trained_model):
    # Fitted to voxel targets (fat by up to half a cell), 60 steps lower the held-out
    # occupancy loss but leave the 64³ mesh 2.7-3x farther from the record's surface
    # samples. The judge refuses the fit as a whole. Whether one part's fitted code
    # still brings the mesh closer (so that one is kept) depends on the CPU's float
    # rounding (an AVX-512 CPU keeps one, an AVX2 one neither); test_fit_judge.py tests
    # the per-part choice on fixed shapes.
    _, shape, result = _fit(two_part_record, trained_model, steps=60, judge="surface", surface_weight=0.0)
    meta = result.shape.metadata
    loss_before, loss_after = (float(x) for x in meta["fit_held_out_loss"].split(" -> "))
    distances = json.loads(meta["fit_mesh_distances"])
    assert loss_after < loss_before and distances["fitted"] > 2 * distances["encoder"]
    kept = meta["fit_kept"]
    assert kept in ("encoder", "partly") and meta["fit_judge"] == "surface"
    assert distances[kept] == min(distances.values())  # the closest candidate is the one kept
    before, after = (float(x) for x in meta["fit_surface_distance"].split(" -> "))
    assert np.isclose(before, distances["encoder"], atol=2e-6) and np.isclose(after, distances[kept], atol=2e-6)
    changed = sum(not np.array_equal(a.z, b.z) for a, b in zip(result.shape.parts, shape.parts, strict=True))
    assert meta["fit_parts_fitted"] == f"{changed} of 2" and changed == (1 if kept == "partly" else 0)
    assert FitConfig().judge == "surface"
    with pytest.raises(ValueError, match="judge"):
        FitConfig(judge="iou")


def test_the_mesh_judge_keeps_a_fit_that_brings_the_mesh_closer(trained_model):
    # Sub-voxel (distance-grid) targets pull the mesh onto the surface; the voxel targets
    # of the test above fatten it (the fat voxel truth), which the judge refuses.
    record = _stool(seat=(0.55, 0.1, 0.3), post=0.35, distance_grids=True)
    _, shape, result = _fit(record, trained_model, steps=60, judge="surface")
    meta = result.shape.metadata
    before, after = (float(x) for x in meta["fit_surface_distance"].split(" -> "))
    assert after < 0.8 * before and meta["fit_kept"] in ("fitted", "partly") and meta["fit_targets"] == "surface"
    assert not all(np.array_equal(a.z, b.z) for a, b in zip(result.shape.parts, shape.parts, strict=True))
    again = _fit(record, trained_model, steps=60, judge="surface")[2]
    assert again.shape.metadata["fit_surface_distance"] == meta["fit_surface_distance"]  # deterministic


def test_fit_verdict_says_what_was_kept_and_why():
    from splice_neural.fit_verdict import fit_verdict

    assert fit_verdict({}) == ""
    assert "no fitting step" in fit_verdict({"fit_kept": "encoder", "fit_steps": "0"})
    kept = fit_verdict({"fit_kept": "fitted", "fit_surface_distance": "0.002000 -> 0.001000"})
    assert kept.startswith("kept the fit") and "encoder 2.00, kept 1.00" in kept
    empty = fit_verdict({"fit_kept": "encoder", "fit_surface_distance": "inf -> inf"})  # the judge's empty mesh
    assert "encoder no surface, kept no surface" in empty and "inf" not in empty
    refused = fit_verdict({"fit_kept": "encoder", "fit_held_out_loss": "0.3 -> 0.4"})
    assert refused.startswith("kept the encoder's codes") and "0.3 -> 0.4" in refused


@pytest.mark.parametrize("units", [False, True])
def test_the_fit_runs_bf16_only_where_the_cpu_has_bf16_units(two_part_record, monkeypatch, units):
    # Emulated bf16 is about 10x slower than fp32: a fit would spend its budget on a few steps.
    import splice_backends.hardware as hardware

    monkeypatch.setattr(hardware, "cpu_has_bf16_units", lambda: units)
    model = tiny_model(seed=0)
    _, _, result = _fit(two_part_record, model, steps=2, bf16=True)
    assert result.shape.metadata["fit_precision"] == ("bf16" if units else "fp32")
    _, _, result = _fit(two_part_record, model, steps=2, bf16=False)
    assert result.shape.metadata["fit_precision"] == "fp32"
