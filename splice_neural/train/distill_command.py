"""``splice distill``: a smaller, faster decoder for a trained checkpoint.

::

    splice distill --data cache/ --out runs/fast --minutes 100
    splice distill --data cache/ --out runs/fast --resume          # continue the same plan
    splice distill --data cache/ --out runs/w96 --config '{"student": {"width": 96}}'

The result, ``OUT/checkpoint``, is a normal checkpoint folder: every command's
``--checkpoint`` takes it, and shapes saved with the teacher decode with it unchanged
(the part encoder and the pose mixer are the teacher's).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from splice_core.errors import InvalidValueError
from splice_neural.train.command import read_overrides


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``distill``."""
    parser.add_argument("--data", required=True, help="prepared data cache (its train split is used)")
    parser.add_argument("--out", required=True, help="output directory (metrics, checkpoint)")
    parser.add_argument("--teacher", default=None, help="checkpoint to distil (default: the bundled one)")
    parser.add_argument("--minutes", type=float, default=None, help="planned length (default 60)")
    parser.add_argument("--sitting-minutes", type=float, default=None, metavar="M", help="stop after M minutes")
    parser.add_argument("--max-steps", type=int, default=None, help="stop after this many steps of this sitting")
    parser.add_argument(
        "--config", default=None, metavar="JSON", help="DistillConfig overrides (an inline JSON object or a file)"
    )
    parser.add_argument("--resume", action="store_true", help="continue from OUT/checkpoint if it holds a state")


def build_config(args: argparse.Namespace):
    """The :class:`DistillConfig` of ``args``: the stored one when resuming, then overrides."""
    from splice_neural.train.distill import CHECKPOINT_DIR, STATE_FILE, DistillConfig

    data: dict = {}
    state = Path(args.out) / CHECKPOINT_DIR / STATE_FILE
    if args.resume and state.is_file():
        data = json.loads(state.read_text(encoding="utf-8"))["config"]
    overrides = read_overrides(args.config)
    if "student" in overrides:
        overrides["student"] = {**data.get("student", DistillConfig().student), **overrides["student"]}
    data = {**data, **overrides}
    if args.minutes is not None:
        data["minutes"] = args.minutes
    try:
        return DistillConfig.from_dict(data)
    except (TypeError, ValueError) as error:
        raise InvalidValueError(f"--config: {error}") from error


def run(args: argparse.Namespace) -> int:
    """Distil, print a JSON summary."""
    from splice_neural.bundled import DEFAULT_CHECKPOINT_DIR
    from splice_neural.data import RecordDataset
    from splice_neural.model.checkpoint import load_checkpoint, read_checkpoint_config
    from splice_neural.train.config import TrainConfig
    from splice_neural.train.distill import Distiller

    config = build_config(args)
    teacher_dir = Path(args.teacher) if args.teacher else DEFAULT_CHECKPOINT_DIR
    if not (teacher_dir / "config.json").is_file():
        raise InvalidValueError(f"--teacher: {teacher_dir} is not a SPLICE checkpoint folder")
    train_dict = read_checkpoint_config(teacher_dir).get("train")
    teacher_train = TrainConfig.from_dict(train_dict) if train_dict else TrainConfig()
    teacher = load_checkpoint(teacher_dir)
    teacher_train = teacher_train.merged({"model": teacher.config.to_dict()})
    data = Path(args.data)
    if not data.is_dir():
        raise InvalidValueError(f"--data: {data} is not a directory")
    records = RecordDataset(data, split="train", cache=True)
    if len(records) == 0:
        raise InvalidValueError(f"--data: {data} has no training records")
    distiller = Distiller(
        teacher,
        teacher_train,
        config,
        records,
        args.out,
        resume=args.resume,
        sitting_minutes=args.sitting_minutes,
        teacher_name=teacher_dir.name if args.teacher is None else str(teacher_dir),
    )
    print(json.dumps(distiller.run(max_steps=args.max_steps), indent=2))
    return 0
