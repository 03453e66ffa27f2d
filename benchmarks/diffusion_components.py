"""Which token components refine loses, printed as one JSON object.

Two measurements on real shapes encoded by the autoencoder, with one diffusion model:

* ``one_step``: RMS error of the denoiser's clean-token estimate x̂₀ against x₀ at noise
  level t, per component (centre, radii, rotation, z; token units, valid parts only),
  beside ``identity``, the error of taking the noisy input ``x_t / sqrt(ᾱ_t)`` as the
  answer. A model no better than identity on a component cannot denoise it.
* ``refine_held``: mean IoU of refined shapes to the input's decode when a set of
  components is held during refine (``refine_shape(hold=...)``: RePaint replacement at
  every step, copied back at the end), so that the component whose noise loses the
  shape shows.

    python benchmarks/diffusion_components.py --data CACHE [--diffusion DIR] [--shapes 8]
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import torch

from splice_neural.diffusion.conditioning import column_mask, generator_for, shape_category, slot_tensor
from splice_neural.diffusion.refine import refine_shape
from splice_neural.diffusion.tokens import shape_slots

COMPONENTS = ("center", "radii", "rotation", "z")
#: Sets of components held during refine, by name.
HELD = {
    "nothing": (),
    "z": ("z",),
    "rotation": ("rotation",),
    "radii": ("radii",),
    "center": ("center",),
    "gaussian": ("center", "radii", "rotation"),
}


def clean_tokens(model, shape) -> tuple[torch.Tensor, int]:
    """(1, P, D) clean tokens of ``shape`` and its number of valid parts (the first slots)."""
    z, g, valid = shape_slots(shape, model.config.max_parts, model.config.latent_dim)
    return slot_tensor(model, z, g, valid)[None], len(shape.valid_indices)


def one_step_errors(model, shapes, ts: list[int]) -> dict:
    """Per t and component: the denoiser's RMS error and the identity's."""
    alpha_bar = model.schedule.alpha_bar
    masks = {c: column_mask(model, [c]) for c in COMPONENTS}
    out = {}
    for t in ts:
        sums = {c: [0.0, 0.0, 0] for c in COMPONENTS}
        for k, shape in enumerate(shapes):
            x0, n = clean_tokens(model, shape)
            noise = torch.randn(x0.shape, generator=generator_for(k))
            steps = torch.full((1,), t, dtype=torch.long)
            x_t = model.schedule.q_sample(x0, steps, noise)
            with torch.no_grad():
                x0_hat, _ = model.predict(x_t, steps, shape_category(model, shape))
            identity = x_t / float(alpha_bar[t]) ** 0.5
            for c, m in masks.items():
                sums[c][0] += float(((x0_hat - x0)[0, :n][:, m] ** 2).sum())
                sums[c][1] += float(((identity - x0)[0, :n][:, m] ** 2).sum())
                sums[c][2] += n * int(m.sum())
        out[str(t)] = {
            c: {"model": round((model_sq / count) ** 0.5, 4), "identity": round((identity_sq / count) ** 0.5, 4)}
            for c, (model_sq, identity_sq, count) in sums.items()
        }
    return out


def main() -> None:
    from splice_apps.evaluation.decoded_shapes import ShapeDecoder
    from splice_apps.evaluation.diffusion_setup import fits, load_real_shapes
    from splice_neural.decoding import load_model, make_backend
    from splice_neural.diffusion import load_diffusion
    from splice_neural.metrics.iou import iou

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True, help="prepared data cache with real test shapes")
    parser.add_argument("--diffusion", default=None, help="diffusion checkpoint (default: the bundled one)")
    parser.add_argument("--checkpoint", default=None, help="autoencoder (default: the bundled one)")
    parser.add_argument("--shapes", type=int, default=8)
    parser.add_argument("--resolution", type=int, default=48)
    parser.add_argument("--ts", type=int, nargs="+", default=[10, 30, 100])
    parser.add_argument("--refine-ts", type=int, nargs="+", default=[10, 100])
    args = parser.parse_args()

    autoencoder = load_model(args.checkpoint)
    model = load_diffusion(args.diffusion) if args.diffusion else load_diffusion()
    model.eval()
    report: dict = {"threads": torch.get_num_threads(), "diffusion": args.diffusion or "bundled"}
    for split in ("test", "train"):
        real = load_real_shapes(args.data, split, autoencoder)
        shapes = [s.shape for s in real if s.shape is not None and fits(model, s.shape)][: args.shapes]
        report[f"one_step_{split}"] = one_step_errors(model, shapes, args.ts)
        if split == "test":
            test_shapes = shapes
    decoder = ShapeDecoder(make_backend("eager", model=autoencoder), args.resolution)
    held_iou: dict = {}
    for t in args.refine_ts:
        for name, held in HELD.items():
            scores = [
                iou(decoder(refine_shape(model, shape, t=t, seed=k, hold=held)).occupied, decoder(shape).occupied)
                for k, shape in enumerate(test_shapes)
            ]
            held_iou.setdefault(str(t), {})[name] = round(float(np.mean(scores)), 3)
    report["refine_held_iou"] = held_iou
    report["shapes"] = len(test_shapes)
    report["resolution"] = args.resolution
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
