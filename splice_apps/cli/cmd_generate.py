"""``splice generate`` and ``splice diffusion-train``: the part-set diffusion model.

``generate`` samples random shapes, completes a shape (``--complete SHAPE --keep
PARTS``) or gives a shape's structure new part codes (``--structure SHAPE``).
``diffusion-train`` trains the model on an encoded training set (shape-set files written
by :func:`splice_neural.diffusion.save_shape_set`, shape files, or folders of them).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from splice_core.errors import InvalidValueError
from splice_core.params import parse_value
from splice_core.shape import PartShape
from splice_neural.bundled import DEFAULT_DIFFUSION_DIR
from splice_neural.diffusion_defaults import (
    COMPLETION_GUIDANCE,
    COMPLETION_RESAMPLE,
    GENERATION_GUIDANCE,
    GENERATION_TRIES,
    WELL_FORMED_CHECK_RESOLUTION,
    WELL_FORMED_LARGEST_SHARE,
    WELL_FORMED_MIN_PARTS,
)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``generate`` and ``diffusion-train`` sub-commands."""
    default_dir = DEFAULT_DIFFUSION_DIR  # splice_neural.bundled imports no torch

    gen = subparsers.add_parser("generate", help="generate shapes with the diffusion model")
    gen.add_argument(
        "--out", type=Path, required=True, help="output shape file (numbered -000, -001, ... when --n > 1)"
    )
    gen.add_argument("--n", type=int, default=1, help="number of shapes (default 1)")
    gen.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    gen.add_argument(
        "--checkpoint", type=Path, default=default_dir, help="diffusion checkpoint folder (default: shipped)"
    )
    gen.add_argument("--steps", type=int, default=100, help="DDIM steps (default 100)")
    gen.add_argument("--eta", type=float, default=1.0, help="sampling noise: 1 stochastic (default), 0 DDIM")
    gen.add_argument(
        "--guidance",
        type=float,
        default=None,
        help=f"classifier-free guidance towards the category (--category, or the completed shape's): default "
        f"{GENERATION_GUIDANCE} for random shapes, {COMPLETION_GUIDANCE} for --complete; 1 = none",
    )
    gen.add_argument(
        "--category", help="random shapes of this category (e.g. chair; a category-conditioned checkpoint)"
    )
    gen.add_argument(
        "--tries",
        type=int,
        default=None,
        help=f"random shapes: draws per shape at most (default {GENERATION_TRIES}); a shape with fewer than "
        f"{WELL_FORMED_MIN_PARTS} parts, or whose mesh ({WELL_FORMED_CHECK_RESOLUTION}³, --check-with) has less "
        f"than {WELL_FORMED_LARGEST_SHARE * 100:.0f} %% of its area in one piece, is drawn again; 1 keeps every "
        "first draw and loads no decoder",
    )
    gen.add_argument(
        "--check-with",
        metavar="CHECKPOINT",
        default=None,
        help="random shapes: the SPLICE checkpoint that meshes each draw for the check "
        "(default: the bundled fast; it must decode the codes the diffusion model draws)",
    )
    mode = gen.add_mutually_exclusive_group()
    mode.add_argument(
        "--complete", type=Path, metavar="SHAPE", help="complete this shape: hold --keep, inpaint the rest"
    )
    mode.add_argument("--structure", type=Path, metavar="SHAPE", help="keep this shape's poses, generate new codes")
    gen.add_argument(
        "--keep", metavar="PARTS", help="with --complete: parts to hold, e.g. 0,1 or seat,back (default all)"
    )
    gen.add_argument(
        "--resample",
        type=int,
        default=COMPLETION_RESAMPLE,
        help=f"with --complete: RePaint resampling per step (default {COMPLETION_RESAMPLE}; 1 = none, faster)",
    )
    gen.set_defaults(func=run_generate)

    train = subparsers.add_parser("diffusion-train", help="train the diffusion model on an encoded training set")
    train.add_argument("--data", type=Path, nargs="+", help="shape-set files, shape files or folders of them")
    train.add_argument("--synthetic", type=int, metavar="N", help="train on N random box chairs instead of --data")
    train.add_argument("--out", type=Path, required=True, help="checkpoint folder (resumed when it holds a run)")
    train.add_argument("--minutes", type=float, help="wall-clock budget of this run")
    train.add_argument("--steps", type=int, help="stop at this total step count")
    train.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    train.add_argument("--config", type=Path, help="JSON file of DiffusionConfig fields (architecture)")
    train.add_argument(
        "--init",
        type=Path,
        metavar="CHECKPOINT",
        help="start a new run from this diffusion checkpoint's weights and token statistics (fine-tune, "
        "e.g. on the codes of a retrained autoencoder); its config is used, so no architecture options",
    )
    train.add_argument("--train-config", type=Path, help="JSON file of DiffusionTrainConfig fields")
    train.add_argument("--width", type=int, help="override DiffusionConfig.width")
    train.add_argument("--layers", type=int, help="override DiffusionConfig.layers")
    train.add_argument("--heads", type=int, help="override DiffusionConfig.heads")
    train.add_argument("--max-parts", type=int, help="override DiffusionConfig.max_parts")
    train.add_argument(
        "--prediction",
        choices=("epsilon", "x0", "v", "preconditioned"),
        help="override DiffusionConfig.prediction (what the denoiser outputs)",
    )
    train.add_argument(
        "--conditioned",
        action="store_true",
        help="condition on the shapes' categories (their 'category' metadata); generate with --category",
    )
    train.add_argument("--batch-size", type=int, help="override DiffusionTrainConfig.batch_size")
    train.add_argument("--lr", type=float, help="override DiffusionTrainConfig.learning_rate")
    train.add_argument("--threads", type=int, help="torch threads for training")
    train.add_argument(
        "--real-share",
        type=real_share_argument,
        metavar="SHARE|CATEGORY=SHARE,...",
        help="share of each category's draws taken from its real (non-procedural) shapes: one share for "
        "every category, or per category (airplane=1.0: airplanes from the real ones only); default: "
        "every shape alike",
    )
    train.add_argument("--no-progress", action="store_true", help="no progress bar")
    train.set_defaults(func=run_train)


def real_share_argument(text: str) -> float | dict[str, float]:
    """``--real-share``: ``0.7`` or ``airplane=1.0,chair=0.5`` (checked by DiffusionTrainConfig)."""
    try:
        if "=" not in text:
            return float(text)
        pairs = [item.split("=", 1) for item in text.split(",") if item.strip()]
        return {name.strip(): float(share) for name, share in pairs}
    except ValueError as error:
        raise argparse.ArgumentTypeError(
            f"--real-share: {text!r} is neither a share nor CATEGORY=SHARE pairs ({error})"
        ) from error


def numbered_path(path: Path, index: int, count: int) -> Path:
    """``out.shape.npz`` -> ``out-003.shape.npz`` when ``count > 1``, else ``path``."""
    if count == 1:
        return path
    stem, dot, suffixes = path.name.partition(".")
    return path.with_name(f"{stem}-{index:03d}{dot}{suffixes}")


def _load_model(directory: Path):
    from splice_neural.checkpoint_files import CONFIG_FILE
    from splice_neural.diffusion.checkpoint import load_diffusion

    if not (directory / CONFIG_FILE).is_file():
        raise InvalidValueError(
            f"no diffusion checkpoint in {directory}; train one with 'splice diffusion-train' or pass --checkpoint"
        )
    return load_diffusion(directory)


def run_generate(args: argparse.Namespace) -> int:
    from splice_core.file_format import load_shape, save_shape
    from splice_core.selection import normalize_selector, select_parts
    from splice_neural.diffusion import complete_shapes, generate_shapes, generate_with_structure

    if args.n < 1:
        raise InvalidValueError(f"--n must be >= 1, got {args.n}")
    if args.keep is not None and args.complete is None:
        raise InvalidValueError("--keep needs --complete SHAPE")
    if args.guidance is not None and args.structure is not None:
        raise InvalidValueError("--guidance is for random shapes and --complete (--structure keeps the poses)")
    if args.category is not None and (args.complete is not None or args.structure is not None):
        raise InvalidValueError("--category is for random shapes (completion uses the shape's own category)")
    random_shapes = args.complete is None and args.structure is None
    if not random_shapes and (args.tries is not None or args.check_with is not None):
        raise InvalidValueError("--tries and --check-with are for random shapes (not --complete or --structure)")
    tries = GENERATION_TRIES if args.tries is None else args.tries
    if tries < 1:
        raise InvalidValueError(f"--tries must be >= 1, got {tries}")
    if tries == 1 and args.check_with is not None:
        raise InvalidValueError("--check-with needs --tries > 1 (one draw is never checked)")
    model = _load_model(args.checkpoint)
    sampling = {"n": args.n, "seed": args.seed, "steps": args.steps, "eta": args.eta}
    # Unset, the library's own defaults apply (guided generation, unguided completion).
    guided = sampling if args.guidance is None else {**sampling, "guidance": args.guidance}
    if args.complete is not None:
        shape = load_shape(args.complete)
        keep = None if args.keep is None else select_parts(shape, normalize_selector(parse_value(args.keep)))
        shapes = complete_shapes(model, shape, keep=keep, resample=args.resample, **guided)
    elif args.structure is not None:
        shapes = generate_with_structure(model, load_shape(args.structure), **sampling)
    else:
        check = None
        if tries > 1:
            from splice_neural.diffusion.well_formed import CHECK_CHECKPOINT, well_formed_check

            check = well_formed_check(args.check_with or CHECK_CHECKPOINT)
            decodes, draws = check.backend.model.config.latent_dim, model.config.latent_dim
            if decodes != draws:
                raise InvalidValueError(
                    f"the check's decoder ({args.check_with or CHECK_CHECKPOINT}) reads codes of size {decodes}, the "
                    f"diffusion model draws codes of size {draws}: pass --check-with CHECKPOINT (the autoencoder "
                    "the diffusion model was trained on) or --tries 1"
                )
        shapes = generate_shapes(model, category=args.category, check=check, tries=tries, **guided)
    for index, shape in enumerate(shapes):
        path = save_shape(shape, numbered_path(args.out, index, len(shapes)))
        print(f"{path}  ({shape.n_valid} parts{_draw_note(shape)})")
    return 0


def _draw_note(shape: PartShape) -> str:
    """``, draw 2`` / ``, 4 draws, none passed the check: the first is kept`` for a checked random shape."""
    from splice_neural.diffusion.generate import CHECK_PASSED

    draws = shape.metadata.get("draws")
    if draws is None:
        return ""
    if shape.metadata.get("check") == CHECK_PASSED:
        return "" if draws == "1" else f", draw {draws}"
    return f", {draws} draws, none passed the check: the first is kept"


def load_training_shapes(paths: list[Path]) -> list[PartShape]:
    """Shapes from shape-set files, shape files and folders of ``*.npz`` files."""
    from splice_core.file_format import load_shape, peek_format
    from splice_neural.diffusion.shape_set import SHAPE_SET_FORMAT, load_shape_set

    files: list[Path] = []
    for path in paths:
        if path.is_dir():
            files.extend(sorted(path.glob("*.npz")))
        elif path.is_file():
            files.append(path)
        else:
            raise InvalidValueError(f"--data {path}: no such file or folder")
    shapes: list[PartShape] = []
    for file in files:
        if peek_format(file) == SHAPE_SET_FORMAT:
            shapes.extend(load_shape_set(file))
        else:
            shapes.append(load_shape(file))
    if not shapes:
        raise InvalidValueError(f"--data {[str(p) for p in paths]}: no shapes found")
    return shapes


def _json_file(path: Path | None) -> dict:
    if path is None:
        return {}
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as error:
        raise InvalidValueError(f"{path}: not valid JSON ({error})") from error
    if not isinstance(data, dict):
        raise InvalidValueError(f"{path}: expected a JSON object of config fields")
    return data


def run_train(args: argparse.Namespace) -> int:
    from splice_neural.diffusion import DiffusionConfig, DiffusionTrainConfig, train_diffusion
    from splice_neural.diffusion.synthetic_part_sets import random_box_chairs
    from splice_neural.diffusion.train import shape_categories

    if args.minutes is None and args.steps is None:
        raise InvalidValueError("give --minutes and/or --steps")
    if (args.data is None) == (args.synthetic is None):
        raise InvalidValueError("give exactly one of --data and --synthetic")
    architecture = ("width", "layers", "heads", "max_parts", "prediction")
    if args.init is not None:
        given = [f"--{name.replace('_', '-')}" for name in architecture if getattr(args, name) is not None]
        given += ["--config"] * (args.config is not None) + ["--conditioned"] * args.conditioned
        if given:
            raise InvalidValueError(f"--init takes the checkpoint's config; drop {', '.join(given)}")
    model_fields = _json_file(args.config)
    for name in architecture:
        if getattr(args, name) is not None:
            model_fields[name] = getattr(args, name)
    train_fields = _json_file(args.train_config)
    for name, field in (
        ("batch_size", "batch_size"),
        ("lr", "learning_rate"),
        ("threads", "threads"),
        ("real_share", "real_share"),
    ):
        if getattr(args, name) is not None:
            train_fields[field] = getattr(args, name)
    latent_dim = model_fields.get("latent_dim", 128)
    if args.synthetic is not None:
        shapes = random_box_chairs(args.synthetic, latent_dim=latent_dim, seed=args.seed)
    else:
        shapes = load_training_shapes(args.data)
    model_fields["latent_dim"] = shapes[0].dim_z
    if args.init is not None:
        from splice_neural.diffusion.checkpoint import read_diffusion_config

        model_fields = read_diffusion_config(args.init)[0].to_dict()
    elif args.conditioned:
        model_fields["categories"] = list(shape_categories(shapes))
        if not model_fields["categories"]:
            raise InvalidValueError("--conditioned: no training shape has 'category' metadata")
    try:
        config = DiffusionConfig.from_dict(model_fields)
        train_config = DiffusionTrainConfig.from_dict(train_fields)
    except (TypeError, ValueError) as error:
        raise InvalidValueError(f"bad config: {error}") from error
    print(f"training on {len(shapes)} shapes (latent size {config.latent_dim}) -> {args.out}")
    result = train_diffusion(
        shapes,
        config,
        args.out,
        minutes=args.minutes,
        seed=args.seed,
        train_config=train_config,
        max_steps=args.steps,
        progress=not args.no_progress,
        init_from=args.init,
    )
    loss = "n/a" if result.loss is None else f"{result.loss:.4f}"
    print(
        f"{'resumed, ' if result.resumed else ''}step {result.step}, loss {loss}, "
        f"{result.elapsed_s / 60:.1f} min in all; {result.shapes_skipped} shapes skipped (too many parts)"
    )
    print(f"checkpoint: {result.directory}")
    return 0
