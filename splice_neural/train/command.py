"""The command line of the trainer: ``splice train`` and ``python -m splice_neural.train``.

Single process::

    splice train --data cache/ --out runs/default --minutes 90

Fine-tuning a checkpoint (its weights and recipe, a fresh optimizer and schedule)::

    splice train --data cache/mine --out runs/mine --init splice_neural/assets/checkpoints/default --minutes 30

Data-parallel (one process per core group, gloo on CPU / nccl on GPU)::

    python -m torch.distributed.run --standalone --nproc_per_node 2 \\
        -m splice_neural.train --data cache/ --out runs/ddp

The options live here, beside the trainer, so the module form (what torchrun launches)
needs no application code; the ``splice`` CLI registers the same options. Training
code is imported only when the command runs, so ``splice --help`` stays light.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from splice_core.errors import InvalidValueError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``train`` (shared with ``python -m splice_neural.train``)."""
    parser.add_argument("--data", required=True, help="prepared data cache (holds manifest.json)")
    parser.add_argument("--out", required=True, help="output directory (metrics, checkpoint)")
    parser.add_argument(
        "--minutes",
        type=float,
        default=None,
        help="planned length of the whole run in minutes of training (the learning-rate schedule spans it; "
        "set once, kept by --resume)",
    )
    parser.add_argument(
        "--sitting-minutes",
        type=float,
        default=None,
        metavar="M",
        help="stop after M minutes of this sitting and save; --resume continues the same schedule",
    )
    parser.add_argument(
        "--replan",
        action="store_true",
        help="with --resume: accept a --minutes that differs from the stored plan (the schedule re-stretches)",
    )
    parser.add_argument(
        "--config",
        default=None,
        metavar="JSON",
        help="TrainConfig overrides: a JSON file or an inline JSON object (partial is fine)",
    )
    parser.add_argument("--resume", action="store_true", help="continue from OUT/checkpoint if it exists")
    parser.add_argument(
        "--init",
        default=None,
        metavar="DIR",
        help="fine-tune: start from this checkpoint's weights and training recipe (its model config; "
        "--config and --minutes on top; fresh optimizer and schedule). Ignored by --resume once OUT has a "
        "checkpoint",
    )


def read_overrides(value: str | None) -> dict[str, Any]:
    """``--config``'s JSON object (inline, or a file's); ``{}`` for None."""
    if value is None:
        return {}
    text = value if value.lstrip().startswith("{") else None
    if text is None:
        path = Path(value)
        if not path.is_file():
            raise InvalidValueError(f"--config: {value} is neither a JSON object nor a file")
        text = path.read_text(encoding="utf-8")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise InvalidValueError(f"--config: invalid JSON ({error})") from error
    if not isinstance(data, dict):
        raise InvalidValueError("--config must be a JSON object")
    return data


def init_checkpoint(args: argparse.Namespace) -> Path | None:
    """The ``--init`` checkpoint folder, or None (not given, or resuming a run that has a state)."""
    from splice_neural.train.trainer import CHECKPOINT_DIR, STATE_FILE

    init = getattr(args, "init", None)
    if init is None or (args.resume and (Path(args.out) / CHECKPOINT_DIR / STATE_FILE).is_file()):
        return None
    return Path(init)


def checkpoint_train_config(directory: Path, option: str = "--init") -> Any:
    """The TrainConfig checkpoint ``directory`` was trained with (its recipe and model):
    where a fine-tune from it starts, and the batches a distillation from it draws.

    Raises:
        InvalidValueError: ``directory`` is not a checkpoint folder (names ``option``).
    """
    from splice_neural.model.checkpoint import read_checkpoint_config
    from splice_neural.model.config import ModelConfig
    from splice_neural.train.config import TrainConfig

    try:
        document = read_checkpoint_config(directory)
    except FileNotFoundError as error:
        raise InvalidValueError(f"{option}: {directory} is not a SPLICE checkpoint folder ({error})") from error
    train_dict = document.get("train")
    config = TrainConfig.from_dict(train_dict) if train_dict else TrainConfig()
    return config.merged({"model": ModelConfig.from_dict(document["model"]).to_dict()})


def build_config(args: argparse.Namespace) -> Any:
    """The TrainConfig for ``args``: stored config when resuming (else the ``--init``
    checkpoint's), then overrides."""
    from splice_neural.checkpoint_files import CONFIG_FILE
    from splice_neural.model.checkpoint import read_checkpoint_config
    from splice_neural.train.config import TrainConfig
    from splice_neural.train.trainer import CHECKPOINT_DIR

    config = TrainConfig()
    stored = Path(args.out) / CHECKPOINT_DIR
    resumed = False
    if args.resume and (stored / CONFIG_FILE).is_file():
        train_dict = read_checkpoint_config(stored).get("train")
        if train_dict:
            config, resumed = TrainConfig.from_dict(train_dict), True
    init = None if resumed else init_checkpoint(args)
    if init is not None:
        config = checkpoint_train_config(init)
    overrides = read_overrides(args.config)
    if args.minutes is not None:
        if resumed and args.minutes != config.minutes and not getattr(args, "replan", False):
            raise InvalidValueError(
                f"--minutes {args.minutes:g}: {args.out} was planned for {config.minutes:g} minutes; --resume keeps "
                "that plan (leave --minutes out), or pass --replan to change it (the learning-rate schedule "
                "then re-stretches)"
            )
        overrides["minutes"] = args.minutes
    try:
        merged = config.merged(overrides) if overrides else config
    except (TypeError, ValueError) as error:
        raise InvalidValueError(f"--config: {error}") from error
    if init is not None and merged.model != config.model:
        raise InvalidValueError(
            f"--init: the weights of {init} need its own model config; leave 'model' out of --config"
        )
    return merged


def training_records(data: str | Path) -> Any:
    """The train split of data cache ``data``, kept in memory after first use (records
    are small: P x (32³ + 64³) bools).

    Raises:
        InvalidValueError: ``data`` is not a folder, or has no training records.
    """
    from splice_neural.data import RecordDataset

    folder = Path(data)
    if not folder.is_dir():
        raise InvalidValueError(f"--data: {folder} is not a directory")
    records = RecordDataset(folder, split="train", cache=True)
    if len(records) == 0:
        raise InvalidValueError(f"--data: {folder} has no training records")
    return records


def run(args: argparse.Namespace) -> int:
    """Load the data cache, train, print a JSON summary (main process)."""
    from splice_neural.data import RecordDataset
    from splice_neural.train.trainer import Trainer

    config = build_config(args)
    train_records = training_records(args.data)
    val_records = RecordDataset(Path(args.data), split="test")
    trainer = Trainer(
        config,
        train_records,
        val_records,
        args.out,
        resume=args.resume,
        sitting_minutes=getattr(args, "sitting_minutes", None),
        init=init_checkpoint(args),
    )
    try:
        summary = trainer.run()
    finally:
        trainer.context.close()
    if trainer.context.is_main:
        print(json.dumps(summary, indent=2))
    return 0
