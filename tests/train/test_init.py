"""``splice train --init DIR``: fine-tuning starts from a checkpoint's weights and recipe."""

import argparse

import pytest
import torch

from splice_apps.cli import cmd_train
from splice_core.errors import InvalidValueError
from splice_neural.model.checkpoint import read_checkpoint_config, save_checkpoint
from splice_neural.model.network import SpliceModel
from splice_neural.train import command
from splice_neural.train.synthetic_records import sample_box_points
from splice_neural.train.trainer import Trainer
from tests.tiny_models import tiny_model_config


def _parse(argv):
    parser = argparse.ArgumentParser()
    cmd_train.register(parser.add_subparsers(dest="command"))
    return parser.parse_args(argv)


@pytest.fixture
def shipped(tmp_path, tiny_train):
    """A checkpoint to fine-tune: seeded random tiny weights and their training recipe."""
    config = tiny_train(lr=3e-4, seed=7)
    torch.manual_seed(3)
    model = SpliceModel(config.model)
    directory = tmp_path / "shipped"
    save_checkpoint(model, config, directory)
    return directory, model, config


def test_init_takes_the_checkpoints_model_and_recipe(shipped, tmp_path):
    directory, _, stored = shipped
    args = _parse(
        [
            "train",
            "--data",
            "d",
            "--out",
            str(tmp_path / "run"),
            "--init",
            str(directory),
            "--minutes",
            "3",
            "--config",
            '{"batch_shapes": 2}',
        ]
    )
    config = command.build_config(args)
    assert config.model == stored.model and config.lr == stored.lr and config.seed == stored.seed
    assert config.minutes == 3.0 and config.batch_shapes == 2
    wider = _parse(
        [
            "train",
            "--data",
            "d",
            "--out",
            str(tmp_path / "run"),
            "--init",
            str(directory),
            "--config",
            '{"model": {"width": 32}}',
        ]
    )
    with pytest.raises(InvalidValueError, match="own model config"):
        command.build_config(wider)
    missing = _parse(["train", "--data", "d", "--out", str(tmp_path / "run"), "--init", str(tmp_path / "nope")])
    with pytest.raises(InvalidValueError, match="not a SPLICE checkpoint"):
        command.build_config(missing)


def test_trainer_starts_from_the_init_weights_with_a_fresh_optimizer(shipped, records, tmp_path):
    directory, model, config = shipped
    trainer = Trainer(
        config.merged({"max_steps": 1, "val_shapes": 0}),
        records,
        [],
        tmp_path / "run",
        sampler=sample_box_points,
        init=directory,
    )
    for name, value in model.state_dict().items():
        torch.testing.assert_close(trainer.model.state_dict()[name], value, rtol=0, atol=0)
    assert trainer.step == 0 and not trainer.optimizer.state
    assert trainer.run()["steps"] == 1
    assert read_checkpoint_config(tmp_path / "run" / "checkpoint")["metadata"]["init"] == str(directory)
    changed = any(not torch.equal(trainer.model.state_dict()[k], v) for k, v in model.state_dict().items())
    assert changed  # it trained from there


def test_init_refuses_a_checkpoint_of_another_model(shipped, records, tiny_train, tmp_path):
    directory, _, _ = shipped
    other = tiny_train(model=tiny_model_config(width=32).to_dict())
    with pytest.raises(InvalidValueError, match="model config differs"):
        Trainer(other, records, [], tmp_path / "run", sampler=sample_box_points, init=directory)


def test_resume_wins_over_init(shipped, tmp_path):
    directory, _, _ = shipped
    out = tmp_path / "run"
    args = _parse(["train", "--data", "d", "--out", str(out), "--init", str(directory), "--resume"])
    assert command.init_checkpoint(args) == directory  # nothing to resume yet
    (out / "checkpoint").mkdir(parents=True)
    (out / "checkpoint" / "train_state.json").write_text("{}")
    assert command.init_checkpoint(args) is None
