import json

import numpy as np
import pytest
import torch
from safetensors.torch import load_file

from splice_core.errors import InvalidValueError
from splice_neural.model.checkpoint import load_checkpoint, read_checkpoint_config
from splice_neural.train.config import TrainConfig
from splice_neural.train.synthetic_records import sample_box_points
from splice_neural.train.trainer import Trainer, learning_rate


def _train(config, records, out, resume=False):
    trainer = Trainer(config, records, records[:1], out, sampler=sample_box_points, resume=resume)
    return trainer, trainer.run()


def test_run_writes_metrics_and_a_loadable_checkpoint(tiny_train, records, tmp_path):
    trainer, summary = _train(tiny_train(max_steps=4), records, tmp_path)
    assert summary["steps"] == 4
    assert set(summary["validation"]) >= {"iou", "ghost", "edit_iou"}
    rows = [json.loads(line) for line in (tmp_path / "metrics.jsonl").read_text().splitlines()]
    kinds = [row["kind"] for row in rows]
    assert kinds.count("train") == 3 and kinds[-2:] == ["val", "end"]  # steps 1, 2 and 4 (log_every_steps=2)
    assert all(np.isfinite(row["total"]) for row in rows if row["kind"] == "train")
    model = load_checkpoint(tmp_path / "checkpoint")
    assert model.config == trainer.config.model
    stored = read_checkpoint_config(tmp_path / "checkpoint")
    assert TrainConfig.from_dict(stored["train"]) == trainer.config
    assert stored["metadata"]["step"] == 4


def test_resume_reproduces_the_uninterrupted_run(tiny_train, records, tmp_path):
    config = tiny_train(max_steps=4, val_shapes=0, lr_final_fraction=1.0)  # constant LR
    _train(config, records, tmp_path / "straight")
    _train(config.merged({"max_steps": 2}), records, tmp_path / "split")
    trainer, summary = _train(config, records, tmp_path / "split", resume=True)
    assert summary["steps"] == 4
    a = load_file(str(tmp_path / "straight" / "checkpoint" / "weights.safetensors"))
    b = load_file(str(tmp_path / "split" / "checkpoint" / "weights.safetensors"))
    for key in a:
        torch.testing.assert_close(a[key], b[key], rtol=1e-5, atol=1e-6)


def test_time_budget_stops_training(tiny_train, records, tmp_path):
    _, summary = _train(tiny_train(minutes=1e-4, val_shapes=0), records, tmp_path)
    assert summary["steps"] <= 1


def test_learning_rate_schedule():
    config = TrainConfig(lr=1e-3, lr_warmup_steps=10, lr_final_fraction=0.1)
    assert learning_rate(config, 0, 0.0) == pytest.approx(1e-4)
    assert learning_rate(config, 50, 0.0) == pytest.approx(1e-3)
    assert learning_rate(config, 50, 0.5) == pytest.approx(0.55e-3)
    assert learning_rate(config, 50, 2.0) == pytest.approx(1e-4)


def test_empty_training_set_is_an_error(tiny_train, tmp_path):
    with pytest.raises(ValueError, match="no training records"):
        Trainer(tiny_train(), [], [], tmp_path, sampler=sample_box_points)


def test_prefetch_draws_the_same_batches(tiny_train, records, tmp_path):
    weights = []
    for prefetch in (False, True):
        config = tiny_train(max_steps=3, val_shapes=0, prefetch=prefetch)
        trainer, _ = _train(config, records, tmp_path / str(prefetch))
        weights.append({k: v.clone() for k, v in trainer.model.state_dict().items()})
    for key in weights[0]:
        torch.testing.assert_close(weights[0][key], weights[1][key], rtol=1e-5, atol=1e-6)


def test_a_finished_run_says_there_is_nothing_to_train(tiny_train, records, tmp_path):
    config = tiny_train(max_steps=2, val_shapes=0)
    _train(config, records, tmp_path)
    with pytest.raises(InvalidValueError, match="nothing to train.*2 steps of 2.*--replan"):
        _train(config, records, tmp_path, resume=True)


def test_sittings_follow_one_planned_schedule(tiny_train, records, tmp_path):

    config = tiny_train(minutes=1000.0, val_shapes=0, lr_warmup_steps=0, lr_final_fraction=0.0)
    trainer = Trainer(config, records, [], tmp_path, sampler=sample_box_points, sitting_minutes=1e-4)
    summary = trainer.run()
    assert 1 <= summary["steps"] <= 2 and summary["elapsed_s"] < 60.0  # stopped by the sitting, then saved
    rows = [json.loads(line) for line in (tmp_path / "metrics.jsonl").read_text().splitlines()]
    first = next(r for r in rows if r["kind"] == "train")
    assert first["step"] == 1  # the first step is logged at once
    # a cosine over the planned 1000 minutes has barely moved after a sitting of seconds
    assert first["lr"] == pytest.approx(config.lr, rel=1e-3)
    resumed = Trainer(config, records, [], tmp_path, sampler=sample_box_points, resume=True, sitting_minutes=1e-4)
    assert resumed.step == summary["steps"] and not resumed.finished
    assert resumed.run()["steps"] > summary["steps"]


def test_weight_average_ships_and_resumes_exactly(tiny_train, records, tmp_path):
    config = tiny_train(max_steps=4, val_shapes=0, lr_final_fraction=1.0, ema_decay=0.9)
    _train(config, records, tmp_path / "straight")
    _train(config.merged({"max_steps": 2}), records, tmp_path / "split")
    _train(config, records, tmp_path / "split", resume=True)
    for name in ("weights.safetensors", "raw_weights.safetensors"):
        a = load_file(str(tmp_path / "straight" / "checkpoint" / name))
        b = load_file(str(tmp_path / "split" / "checkpoint" / name))
        for key in a:
            torch.testing.assert_close(a[key], b[key], rtol=1e-5, atol=1e-6)
    averaged = load_file(str(tmp_path / "straight" / "checkpoint" / "weights.safetensors"))
    raw = load_file(str(tmp_path / "straight" / "checkpoint" / "raw_weights.safetensors"))
    assert any(not torch.equal(averaged[k], raw[k]) for k in raw)  # the checkpoint holds the average
    assert load_checkpoint(tmp_path / "straight" / "checkpoint") is not None


def test_bf16_training_without_bf16_units_warns(tiny_train, records, tmp_path, monkeypatch):
    import warnings

    import splice_backends.hardware as hardware

    monkeypatch.setattr(hardware, "cpu_has_bf16_units", lambda: False)
    with pytest.warns(RuntimeWarning, match="training with bf16.*no bf16 matrix units"):
        Trainer(tiny_train(bf16=True), records, [], tmp_path, sampler=sample_box_points)
    monkeypatch.setattr(hardware, "cpu_has_bf16_units", lambda: True)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        Trainer(tiny_train(bf16=True), records, [], tmp_path / "b", sampler=sample_box_points)
    monkeypatch.setattr(hardware, "cpu_has_bf16_units", lambda: False)
    with warnings.catch_warnings():  # fp32 asks nothing of the hardware
        warnings.simplefilter("error", RuntimeWarning)
        Trainer(tiny_train(), records, [], tmp_path / "c", sampler=sample_box_points)
