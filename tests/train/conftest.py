import numpy as np
import pytest

from splice_neural.train.config import TrainConfig
from splice_neural.train.synthetic_records import make_box_chair, make_random_boxes
from tests.tiny_models import TINY_MODEL


def tiny_train_config(**overrides) -> TrainConfig:
    base = dict(
        model=TINY_MODEL,
        batch_shapes=3,
        n_uniform=64,
        n_surface=64,
        progress=False,
        val_shapes=1,
        val_resolution=8,
        val_every_minutes=0,
        checkpoint_every_minutes=0,
        log_every_steps=2,
        lr_warmup_steps=0,
        minutes=1000.0,
        num_threads=1,
    )
    base.update(overrides)
    return TrainConfig.from_dict(base)


@pytest.fixture
def tiny_train():
    return tiny_train_config


@pytest.fixture
def records():
    rng = np.random.default_rng(0)
    out = [make_box_chair(rng, voxel_resolution=8, grid_resolution=16) for _ in range(2)]
    out += [make_random_boxes(rng, n, voxel_resolution=8, grid_resolution=16) for n in (2, 4)]
    return out


@pytest.fixture(autouse=True)
def _one_thread(one_torch_thread):
    """Every test here runs tiny networks on one thread (see the root conftest)."""
