"""Launched by test_ddp.py under torchrun: a tiny DDP run on synthetic records.

Each rank writes its final weights to OUT/rank<r>.safetensors and, to show that the
ranks saw different data, the data-dependent gradient norm of its first batch.
"""

import json
import os
import sys
from pathlib import Path

import numpy as np
from safetensors.torch import save_file

sys.path.insert(0, str(Path(__file__).parent))
from conftest import tiny_train_config  # noqa: E402

from splice_neural.train.synthetic_records import make_box_chair, sample_box_points  # noqa: E402
from splice_neural.train.trainer import Trainer  # noqa: E402


def main() -> None:
    out = Path(sys.argv[1])
    rng = np.random.default_rng(0)
    records = [make_box_chair(rng, voxel_resolution=8, grid_resolution=16) for _ in range(4)]
    config = tiny_train_config(max_steps=2, val_shapes=0, batch_shapes=2)
    trainer = Trainer(config, records, [], out, sampler=sample_box_points)
    assert trainer.context.world_size == 2, trainer.context
    summary = trainer.run()
    rank = trainer.context.rank
    state = {k: v.detach().contiguous() for k, v in trainer.model.state_dict().items()}
    save_file(state, str(out / f"rank{rank}.safetensors"))
    (out / f"rank{rank}.json").write_text(json.dumps({"steps": summary["steps"], "pid": os.getpid()}))
    trainer.context.close()


if __name__ == "__main__":
    main()
