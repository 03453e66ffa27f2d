"""``splice distill``: a smaller, faster decoder for a trained checkpoint.

::

    splice distill --data cache/ --out runs/fast --minutes 100
    splice distill --data cache/ --out runs/fast --resume          # continue the same plan
    splice distill --data cache/ --out runs/w96 --config '{"student": {"width": 96}}'
    splice distill --data cache/ --out runs/fast --resume --minutes 160 \
        --config '{"augment": {"part_rotate_prob": 0.4, "rotate_max_angle": 1.5708}}'

The result, ``OUT/checkpoint``, is a normal checkpoint folder: every command's
``--checkpoint`` takes it, and shapes saved with the teacher decode with it unchanged
(the part encoder and the pose mixer are the teacher's).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from splice_core.errors import InvalidValueError
from splice_neural.train.command import checkpoint_train_config, read_overrides, training_records


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``distill``."""
    parser.add_argument("--data", required=True, help="prepared data cache (its train split is used)")
    parser.add_argument("--out", required=True, help="output directory (metrics, checkpoint)")
    parser.add_argument(
        "--teacher", default=None, help="checkpoint to distil: a folder or a bundled name (default: default)"
    )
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
    defaults = DistillConfig()
    for nested in ("student", "augment"):  # merged field by field, not replaced
        if isinstance(overrides.get(nested), dict):
            overrides[nested] = {**data.get(nested, getattr(defaults, nested)), **overrides[nested]}
    data = {**data, **overrides}
    if args.minutes is not None:
        data["minutes"] = args.minutes
    try:
        return DistillConfig.from_dict(data)
    except (TypeError, ValueError) as error:
        raise InvalidValueError(f"--config: {error}") from error


def run(args: argparse.Namespace) -> int:
    """Distil, print a JSON summary."""
    from splice_neural.bundled import resolve_checkpoint
    from splice_neural.model.checkpoint import load_checkpoint
    from splice_neural.train.distill import Distiller

    config = build_config(args)
    teacher_dir = resolve_checkpoint(args.teacher)
    teacher_train = checkpoint_train_config(teacher_dir, "--teacher")
    distiller = Distiller(
        load_checkpoint(teacher_dir),
        teacher_train,
        config,
        training_records(args.data),
        args.out,
        resume=args.resume,
        sitting_minutes=args.sitting_minutes,
        teacher_name=teacher_dir.name if args.teacher is None else str(args.teacher),
    )
    print(json.dumps(distiller.run(max_steps=args.max_steps), indent=2))
    return 0
