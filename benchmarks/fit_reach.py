"""How far a fit can reach with the decoder frozen (the product's fit) and with it tuned.

Issue 14 asks for a fit of the part codes ``z`` with the decoder frozen. This measures
what that leaves on the table: for each real record, three shapes over the same budget
and the same training points (:func:`splice_neural.fitting._point_pool`: surface-labelled,
40 % of the batches with one part moved, the level-set term), each scored by
:func:`splice_neural.fidelity.evaluate_shape` (64³ reconstruction IoU, IoU after the
protocol's move / rotate / scale of the largest part, ghost after the move):

* ``feed_forward``: the encoder's codes;
* ``fitted``: :func:`splice_neural.fitting.fit_shape` (codes only, decoder frozen, judged by its mesh);
* ``tuned``: the codes and every decoder weight optimised together (Adam, ``--decoder-lr``),
  no judge, measured through the tuned decoder: a per-shape decoder, which the product
  does not have; the point is how much of the gap is the frozen decoder's.

    python benchmarks/fit_reach.py --data CACHE_SDF [--seconds 30] [--keys partnet_2320 ...]
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
import time
from collections import defaultdict

import numpy as np
import torch

from splice_neural.data import RecordDataset
from splice_neural.decoding import load_model, make_backend
from splice_neural.encoding import encode_record
from splice_neural.fidelity import evaluate_shape
from splice_neural.fitting import FitConfig, _point_pool, _shape_with, batch_loss, fit_shape

#: Decoder weights a tuned fit may change: all of them, or only the occupancy head
#: (``norm_out`` and the MLP after the attention blocks, 9 % of the default decoder's weights).
TUNED_WEIGHTS = ("all", "head")


def tuned_parameters(model, which: str) -> list[torch.nn.Parameter]:
    """The decoder weights of ``model`` that a ``which`` (:data:`TUNED_WEIGHTS`) fit changes."""
    if which == "all":
        return list(model.decoder.parameters())
    return [*model.decoder.norm_out.parameters(), *model.decoder.occupancy_mlp.parameters()]


def tuned_fit(
    model, shape, record, config: FitConfig, decoder_lr: float, which: str = "all"
) -> tuple[object, object, int]:
    """(tuned model copy, shape with its codes, steps): z and the decoder fitted together for ``config.seconds``."""
    tuned = copy.deepcopy(model).eval()
    tuned.requires_grad_(False)
    weights = tuned_parameters(tuned, which)
    for weight in weights:
        weight.requires_grad_(True)
    z0, g0, valid = (torch.as_tensor(a)[None] for a in shape.to_padded())
    z0, g0 = z0.float(), g0.float()
    z = z0.clone().requires_grad_(True)
    optimizer = torch.optim.Adam([{"params": [z], "lr": config.lr}, {"params": weights, "lr": decoder_lr}])
    pool = _point_pool(record, config, torch.device("cpu"), surface=True)
    pool.pop()  # the held-out batch, as the product's fit
    start, steps = time.monotonic(), 0
    while steps == 0 or time.monotonic() - start < config.seconds:
        _, loss, _ = batch_loss(tuned, z, z0, g0, valid, pool[steps % len(pool)], config, bf16=False)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        steps += 1
    tuned.requires_grad_(False)
    return tuned, _shape_with(shape, z.detach()[0].numpy(), None), steps


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True)
    parser.add_argument("--seconds", type=float, default=30.0, help="budget of each fit")
    parser.add_argument("--decoder-lr", type=float, default=1e-4)
    parser.add_argument("--tune", choices=TUNED_WEIGHTS, default="all", help="decoder weights the tuned fit changes")
    parser.add_argument("--no-fitted", action="store_true", help="skip the product's fit (feed-forward and tuned only)")
    parser.add_argument(
        "--moved-share", type=float, default=FitConfig().moved_share, help="share of batches with a part moved"
    )
    parser.add_argument(
        "--foreign",
        action="store_true",
        help="also decode the previous record of the category (its encoder's codes) through this one's tuned "
        "decoder: what a part borrowed by `mix` would look like (rows foreign_base / foreign_tuned, IoU only)",
    )
    parser.add_argument("--grid-sample", type=int, default=40000)
    parser.add_argument("--keys", nargs="+", default=None, help="only these records (default: every real test one)")
    args = parser.parse_args(argv)
    torch.manual_seed(0)
    model = load_model(None).eval()
    backend = make_backend("eager", model=model, device="cpu")
    dataset = RecordDataset(args.data, split="test")
    config = FitConfig(seconds=args.seconds, moved_share=args.moved_share, bf16=False)
    rows: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    previous: dict[str, tuple] = {}  # category -> (record, encoder's shape) of the last record seen
    for index, entry in enumerate(dataset.entries):
        key = str(entry["key"])
        if not key.startswith("real/") or (args.keys and key.rsplit("/", 1)[-1] not in args.keys):
            continue
        record = dataset[index]
        shape = encode_record(model, record)
        fitted = None if args.no_fitted else fit_shape(model, shape, record, config)
        tuned_model, tuned_shape, tuned_steps = tuned_fit(model, shape, record, config, args.decoder_lr, args.tune)
        tuned_backend = make_backend("eager", model=tuned_model, device="cpu")
        scored = {
            "feed_forward": evaluate_shape(backend, shape, record, grid_sample=args.grid_sample, truth="surface"),
            "tuned": evaluate_shape(tuned_backend, tuned_shape, record, grid_sample=args.grid_sample, truth="surface"),
        }
        if fitted is not None:
            scored["fitted"] = evaluate_shape(
                backend, fitted.shape, record, grid_sample=args.grid_sample, truth="surface"
            )
        if args.foreign and record.category in previous:
            other_record, other_shape = previous[record.category]
            for name, through in (("foreign_base", backend), ("foreign_tuned", tuned_backend)):
                scored[name] = evaluate_shape(
                    through, other_shape, other_record, edits=(), grid_sample=args.grid_sample, truth="surface"
                )
        previous[record.category] = (record, shape)
        for name, row in scored.items():
            rows[record.category][name].append(row)
        rows[record.category]["steps"].append({"tuned": tuned_steps} | ({"fitted": fitted.steps} if fitted else {}))
        print(key, json.dumps({k: {m: round(x, 3) for m, x in r.items()} for k, r in scored.items()}), file=sys.stderr)
    summary = {
        category: {
            "shapes": len(groups["tuned"]),
            "foreign_pairs": len(groups["foreign_tuned"]),
            "steps": {arm: float(np.mean([s[arm] for s in groups["steps"]])) for arm in groups["steps"][0]},
            **{
                arm: {m: round(float(np.mean([r[m] for r in groups[arm]])), 4) for m in groups[arm][0]}
                for arm in ("feed_forward", "fitted", "tuned", "foreign_base", "foreign_tuned")
                if groups[arm]
            },
        }
        for category, groups in rows.items()
    }
    summary["seconds_per_fit"] = args.seconds
    summary["decoder_lr"] = args.decoder_lr
    summary["tuned_weights"] = args.tune
    summary["moved_share"] = args.moved_share
    summary["threads"] = torch.get_num_threads()
    print(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
