"""Making the bundled samples: generate each sample's procedural shape and encode it.

``python -m splice_neural.samples --out splice_core/assets/samples`` re-encodes every
bundled sample with the bundled checkpoint (run it from a source checkout after a new
checkpoint ships); nothing is written unless a directory is named.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from splice_core.file_format import save_shape
from splice_core.samples import BUNDLED, SAMPLE_SOURCES
from splice_core.shape import PartShape


def encode_sample(model: object, name: str = "chair") -> PartShape:
    """Generate the procedural shape behind bundled sample ``name`` and encode it with ``model``."""
    from splice_neural.data.canonical import canonicalize
    from splice_neural.data.procedural import generate
    from splice_neural.encoding import encode_mesh

    category, seed = SAMPLE_SOURCES[name]
    shape = encode_mesh(model, canonicalize(generate(category, seed)))
    return shape.with_metadata(name=f"sample-{name}", category=category, source=f"procedural:{category}:{seed}")


def main(argv: Sequence[str] | None = None) -> None:
    """Encode every bundled sample with the bundled checkpoint into ``--out``."""
    from splice_neural.decoding import load_model

    parser = argparse.ArgumentParser(prog="python -m splice_neural.samples", description=__doc__.split("\n")[0])
    parser.add_argument("--out", required=True, type=Path, help="directory to write <name>.shape.npz into")
    parser.add_argument("--checkpoint", default=None, help="checkpoint directory (default: the bundled one)")
    args = parser.parse_args(argv)
    model = load_model(args.checkpoint)
    args.out.mkdir(parents=True, exist_ok=True)
    for name in BUNDLED:
        target = args.out / f"{name}.shape.npz"
        shape = encode_sample(model, name)
        save_shape(shape, target)
        print(f"{target}: {len(shape)} parts, labels {sorted(set(map(str, shape.labels)))}")


if __name__ == "__main__":
    main()
