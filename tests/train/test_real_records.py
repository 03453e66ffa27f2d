"""Training on real ``TrainingRecord``s from the data layer (small resolutions)."""

import json

import numpy as np
import pytest

pytest.importorskip("splice_neural.data.record")

from splice_neural.data import build_record, canonicalize, sample_training_points  # noqa: E402
from splice_neural.data.procedural import generate  # noqa: E402
from splice_neural.train.augment import select_parts  # noqa: E402
from splice_neural.train.batch import build_batch  # noqa: E402
from splice_neural.train.trainer import Trainer  # noqa: E402
from splice_neural.train.validate import evaluate_record  # noqa: E402


@pytest.fixture(scope="module")
def real_records():
    return [
        build_record(
            canonicalize(generate("chair", seed)),
            voxel_resolution=8,
            occupancy_resolution=24,
            n_surface=1024,
            rng=np.random.default_rng(seed),
        )
        for seed in (0, 1)
    ]


def test_select_parts_builds_a_valid_record(real_records):
    record = real_records[0]
    sub = select_parts(record, np.array([1, 0, 1]))
    assert sub.n_parts == 3 and type(sub) is type(record)
    assert np.all(np.diff(sub.surface_part) >= 0)
    # Slot 0 and slot 2 are the same part: their voxels are shared (-2), never empty.
    np.testing.assert_array_equal(sub.label_grid != -1, record.occupancy_grids[[0, 1]].any(0))


def test_batch_from_real_records_with_edits(tiny_train, real_records):
    config = tiny_train(augment={"part_edit_prob": 1.0, "part_drop_prob": 0.5, "part_copy_prob": 0.5})
    batch = build_batch(real_records, np.random.default_rng(0), config, sample_training_points)
    assert batch.points.shape == (2, 128, 3)
    assert 0.3 < float(batch.occupancy.mean()) < 0.7  # the data layer balances in/out
    assert bool(((batch.point_part >= 0) == (batch.occupancy > 0.5)).all())


def test_trainer_runs_on_real_records(tiny_train, real_records, tmp_path):
    config = tiny_train(max_steps=2, batch_shapes=2)
    summary = Trainer(config, real_records, real_records[:1], tmp_path).run()
    assert summary["steps"] == 2 and 0.0 <= summary["validation"]["iou"] <= 1.0
    rows = [json.loads(x) for x in (tmp_path / "metrics.jsonl").read_text().splitlines()]
    assert rows[-1]["kind"] == "end"


def test_evaluate_record_keys(tiny_train, real_records):
    from splice_neural.model.network import SpliceModel

    model = SpliceModel(tiny_train().model)
    metrics = evaluate_record(model, real_records[0], resolution=8)
    assert set(metrics) == {"iou", "edit_iou", "ghost"}
