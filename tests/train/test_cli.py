import argparse
import json

import pytest

from splice_apps.cli import cmd_train
from splice_core.errors import InvalidValueError
from splice_neural.model.checkpoint import save_checkpoint
from splice_neural.model.network import SpliceModel
from splice_neural.train import command


def _parse(argv):
    parser = argparse.ArgumentParser()
    cmd_train.register(parser.add_subparsers(dest="command"))
    return parser.parse_args(argv)


def test_register_adds_train(tmp_path):
    args = _parse(["train", "--data", "d", "--out", "o", "--minutes", "5", "--resume"])
    assert args.func is command.run
    assert (args.data, args.out, args.minutes, args.resume, args.config) == ("d", "o", 5.0, True, None)


def test_register_adds_distill():
    from splice_neural.train import distill_command

    args = _parse(["distill", "--data", "d", "--out", "o", "--minutes", "5", "--max-steps", "3"])
    assert args.func is distill_command.run
    assert (args.data, args.out, args.minutes, args.max_steps, args.teacher) == ("d", "o", 5.0, 3, None)


def test_config_overrides_inline_and_file(tmp_path):
    args = _parse(
        ["train", "--data", "d", "--out", str(tmp_path), "--config", '{"batch_shapes": 3, "model": {"width": 64}}']
    )
    config = command.build_config(args)
    assert config.batch_shapes == 3 and config.model.width == 64 and config.model.heads == 8
    path = tmp_path / "c.json"
    path.write_text(json.dumps({"bf16": True}))
    args = _parse(["train", "--data", "d", "--out", str(tmp_path), "--config", str(path), "--minutes", "2"])
    config = command.build_config(args)
    assert config.bf16 and config.minutes == 2.0


def test_bad_config_is_a_user_error(tmp_path):
    for value in ('{"no_such_field": 1}', "missing.json", "[1]"):
        args = _parse(["train", "--data", "d", "--out", str(tmp_path), "--config", value])
        with pytest.raises(InvalidValueError):
            command.build_config(args)


def test_resume_reads_the_stored_config(tmp_path, tiny_train):
    stored = tiny_train(seed=11)
    save_checkpoint(SpliceModel(stored.model), stored, tmp_path / "checkpoint")
    args = _parse(["train", "--data", "d", "--out", str(tmp_path), "--resume"])
    config = command.build_config(args)
    assert config.seed == 11 and config.model == stored.model and config.minutes == stored.minutes


def test_resume_keeps_the_planned_length_unless_replanned(tmp_path, tiny_train):
    stored = tiny_train(seed=11, minutes=30.0)
    save_checkpoint(SpliceModel(stored.model), stored, tmp_path / "checkpoint")
    same = _parse(["train", "--data", "d", "--out", str(tmp_path), "--resume", "--minutes", "30"])
    assert command.build_config(same).minutes == 30.0
    longer = ["train", "--data", "d", "--out", str(tmp_path), "--resume", "--minutes", "90"]
    with pytest.raises(InvalidValueError, match="planned for 30 minutes.*--replan"):
        command.build_config(_parse(longer))
    assert command.build_config(_parse([*longer, "--replan"])).minutes == 90.0
    fresh = _parse(["train", "--data", "d", "--out", str(tmp_path / "new"), "--minutes", "5", "--sitting-minutes", "2"])
    assert command.build_config(fresh).minutes == 5.0 and fresh.sitting_minutes == 2.0
