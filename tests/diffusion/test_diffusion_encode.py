import numpy as np
import torch

from splice_neural.diffusion import encode_training_set, train_diffusion
from splice_neural.diffusion.config import DiffusionTrainConfig
from splice_neural.model.config import ModelConfig
from splice_neural.model.network import SpliceModel
from splice_neural.train.synthetic_records import make_box_chair
from tests.diffusion.diffusion_helpers import tiny_config
from tests.tiny_models import TINY_MODEL

TINY_AUTOENCODER = {**TINY_MODEL, "cross_attention_layers": 1, "point_frequencies": 2, "pose_frequencies": 2}


def test_encoded_records_become_labelled_part_sets_that_train(tmp_path):
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(0)
        autoencoder = SpliceModel(ModelConfig(**TINY_AUTOENCODER))
    rng = np.random.default_rng(0)
    records = [make_box_chair(rng, voxel_resolution=8, grid_resolution=8) for _ in range(3)]
    shapes = encode_training_set(autoencoder, records)
    assert [len(s) for s in shapes] == [6, 6, 6]
    assert shapes[0].labels == ("seat", "back", "leg", "leg", "leg", "leg")
    assert shapes[0].dim_z == 8 and shapes[0].metadata["source"].startswith("synthetic")
    assert autoencoder.training  # mode restored
    result = train_diffusion(
        shapes, tiny_config(z_std=None), tmp_path, max_steps=2, train_config=DiffusionTrainConfig(), progress=False
    )
    assert result.step == 2
