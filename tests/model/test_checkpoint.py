import json

import pytest
import torch

from splice_neural.checkpoint_files import CONFIG_FILE, WEIGHTS_FILE
from splice_neural.model.checkpoint import load_checkpoint, read_checkpoint_config, save_checkpoint
from splice_neural.model.config import ModelConfig
from splice_neural.model.network import SpliceModel


def test_roundtrip(tmp_path, tiny_config, tiny_inputs):
    torch.manual_seed(3)
    model = SpliceModel(tiny_config).eval()
    save_checkpoint(model, tiny_config, tmp_path / "ckpt", metadata={"step": 7})
    assert sorted(p.name for p in (tmp_path / "ckpt").iterdir()) == [CONFIG_FILE, WEIGHTS_FILE]
    loaded = load_checkpoint(tmp_path / "ckpt")
    assert loaded.config == tiny_config
    with torch.no_grad():
        a = model(*tiny_inputs)
        b = loaded(*tiny_inputs)
    torch.testing.assert_close(a, b)
    document = read_checkpoint_config(tmp_path / "ckpt")
    assert document["metadata"] == {"step": 7} and document["train"] is None
    # The weights file is safetensors: an 8-byte little-endian header length, then JSON.
    raw = (tmp_path / "ckpt" / WEIGHTS_FILE).read_bytes()
    header = json.loads(raw[8 : 8 + int.from_bytes(raw[:8], "little")])
    assert "encoder.latent_head.weight" in header


def test_training_config_is_stored(tmp_path, tiny_config):
    from splice_neural.train.config import TrainConfig

    config = TrainConfig(model=tiny_config, seed=5)
    save_checkpoint(SpliceModel(tiny_config), config, tmp_path)
    assert read_checkpoint_config(tmp_path)["train"]["seed"] == 5
    assert load_checkpoint(tmp_path).config == tiny_config


def test_mismatched_config_and_bad_format(tmp_path, tiny_config):
    with pytest.raises(ValueError, match="match"):
        save_checkpoint(SpliceModel(tiny_config), ModelConfig(), tmp_path)
    (tmp_path / CONFIG_FILE).write_text(json.dumps({"format": "pickle"}))
    with pytest.raises(ValueError, match="not a SPLICE checkpoint"):
        load_checkpoint(tmp_path)


def test_default_scale_fits_size_budget(tmp_path):
    model = SpliceModel(ModelConfig())
    save_checkpoint(model, model.config, tmp_path)
    size = sum(p.stat().st_size for p in tmp_path.iterdir())
    assert size <= 25 * 1024 * 1024


def test_unreadable_config_names_the_file(tmp_path):
    from splice_core.errors import InvalidValueError

    (tmp_path / CONFIG_FILE).write_text("{not json")
    with pytest.raises(InvalidValueError, match=r"config\.json: not readable as JSON"):
        load_checkpoint(tmp_path)
    (tmp_path / CONFIG_FILE).write_text("[1, 2]")
    with pytest.raises(InvalidValueError, match="not a SPLICE checkpoint"):
        load_checkpoint(tmp_path)
