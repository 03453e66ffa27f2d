import json

import attrs
import numpy as np
import pytest
import torch
from safetensors.torch import load_file

from splice_neural.diffusion import (
    DiffusionTrainConfig,
    load_diffusion,
    load_shape_set,
    save_shape_set,
    train_diffusion,
)
from splice_neural.diffusion.synthetic_part_sets import random_box_chairs
from tests.diffusion.diffusion_helpers import LATENT, tiny_config

# One thread: on a busy shared 2-core machine two OpenMP threads can be 10x slower.
FAST = DiffusionTrainConfig(
    batch_size=8, learning_rate=3e-3, warmup_steps=5, ema_decay=0.9, log_every=10, checkpoint_every=1000, threads=1
)


def _losses(directory):
    rows = [json.loads(line) for line in (directory / "train_log.jsonl").read_text().splitlines()]
    return [row["loss"] for row in rows if "loss" in row]


def test_tiny_denoiser_overfits_a_toy_set(tmp_path, chairs):
    result = train_diffusion(
        chairs[:4], tiny_config(z_std=None), tmp_path, seed=0, train_config=FAST, max_steps=200, progress=False
    )
    losses = _losses(tmp_path)
    assert result.step == 200 and len(losses) == 20
    assert np.mean(losses[-3:]) < 0.6 * np.mean(losses[:2])
    model = load_diffusion(tmp_path)
    assert model.config.z_std is not None and model.config.z_std > 0


def test_resume_continues_bit_identically(tmp_path, chairs):
    straight, split = tmp_path / "straight", tmp_path / "split"
    kwargs = dict(seed=4, train_config=FAST, progress=False)
    train_diffusion(chairs, tiny_config(), straight, max_steps=12, **kwargs)
    first = train_diffusion(chairs, tiny_config(), split, max_steps=7, **kwargs)
    second = train_diffusion(chairs, tiny_config(), split, max_steps=12, **kwargs)
    assert not first.resumed and second.resumed and second.step == 12
    a = load_file(str(straight / "weights.safetensors"))
    b = load_file(str(split / "weights.safetensors"))
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_too_many_parts_are_skipped(tmp_path):
    shapes = random_box_chairs(6, latent_dim=LATENT, seed=2)
    result = train_diffusion(shapes, tiny_config(max_parts=8), tmp_path, train_config=FAST, max_steps=2, progress=False)
    assert result.shapes_used + result.shapes_skipped == 6
    assert result.shapes_used == sum(s.n_valid <= 8 for s in shapes)


def test_shape_set_round_trip(tmp_path, chairs):
    path = save_shape_set(chairs, tmp_path / "set.npz")
    assert load_shape_set(path) == list(chairs)


def test_init_from_a_checkpoint_starts_from_its_weights_and_token_statistics(tmp_path, chairs):
    source = tmp_path / "source"
    train_diffusion(chairs, tiny_config(z_std=None), source, seed=1, train_config=FAST, max_steps=20, progress=False)
    trained = load_diffusion(source)
    # A different data set would measure other statistics; the fine-tune keeps the source's.
    others = random_box_chairs(6, latent_dim=LATENT, seed=9)
    result = train_diffusion(
        others,
        tiny_config(z_std=None),
        tmp_path / "tuned",
        seed=2,
        train_config=FAST,
        max_steps=1,
        progress=False,
        init_from=source,
    )
    tuned = load_diffusion(tmp_path / "tuned")
    assert result.step == 1 and not result.resumed
    assert tuned.config == trained.config
    before, after = trained.state_dict(), tuned.state_dict()
    # one small step away from the source, nowhere near a fresh initialisation
    fresh = train_diffusion(
        others, tiny_config(z_std=None), tmp_path / "fresh", seed=2, train_config=FAST, max_steps=1, progress=False
    )
    assert fresh.step == 1
    scratch = load_diffusion(tmp_path / "fresh").state_dict()
    distance = sum((after[k] - before[k]).norm() for k in before)
    assert distance < 0.1 * sum((scratch[k] - before[k]).norm() for k in before)
    start = json.loads((tmp_path / "tuned" / "train_log.jsonl").read_text().splitlines()[0])
    assert start["init_from"]["checkpoint"] == str(source) and start["init_from"]["step"] == 20


def test_init_is_refused_for_another_architecture_and_ignored_by_a_resume(tmp_path, chairs):
    import pytest

    from splice_core.errors import InvalidValueError

    source = tmp_path / "source"
    train_diffusion(chairs, tiny_config(), source, train_config=FAST, max_steps=2, progress=False)
    with pytest.raises(InvalidValueError, match="different config.*width"):
        train_diffusion(
            chairs,
            tiny_config(width=64),
            tmp_path / "x",
            train_config=FAST,
            max_steps=1,
            progress=False,
            init_from=source,
        )
    run = tmp_path / "run"
    train_diffusion(chairs, tiny_config(), run, train_config=FAST, max_steps=3, progress=False, init_from=source)
    again = train_diffusion(
        chairs, tiny_config(), run, train_config=FAST, max_steps=5, progress=False, init_from=source
    )
    assert again.resumed and again.step == 5


def _sourced(chairs, sources_and_categories):
    return [
        chair.with_metadata(source=source, category=category)
        for chair, (source, category) in zip(chairs, sources_and_categories, strict=False)
    ]


def test_real_share_weights_each_category_by_its_sources(chairs):
    from splice_neural.diffusion.train import sampling_weights

    labelled = _sourced(
        chairs,
        [
            ("real.npz", "chair"),
            ("procedural:chair:0", "chair"),
            ("procedural:chair:1", "chair"),
            ("procedural:chair:2", "chair"),
            ("procedural:lamp:0", "lamp"),
            ("procedural:lamp:1", "lamp"),
        ],
    )
    assert sampling_weights(labelled, None) is None
    weights = sampling_weights(labelled, 0.75).numpy()
    # chairs keep 4/6 of the draws, 3/4 of them the one real chair; the lamps (one source) stay uniform
    np.testing.assert_allclose(weights, [0.5, 1 / 18, 1 / 18, 1 / 18, 1 / 6, 1 / 6])
    named = sampling_weights(labelled, {"chair": 1.0}).numpy()
    np.testing.assert_allclose(named, [4 / 6, 0, 0, 0, 1 / 6, 1 / 6])
    np.testing.assert_allclose(sampling_weights(labelled, {"lamp": 0.2}).numpy(), np.full(6, 1 / 6))


def test_a_real_share_outside_0_1_is_refused():
    for bad in (1.5, -0.1, {"chair": 2.0}, {"chair": "all"}):
        with pytest.raises(ValueError, match="real_share"):
            DiffusionTrainConfig(real_share=bad)


def test_real_share_trains_and_is_logged(tmp_path, chairs):
    labelled = _sourced(chairs, [("real.npz", "chair")] + [(f"procedural:chair:{k}", "chair") for k in range(7)])
    config = attrs.evolve(FAST, real_share=0.9)
    result = train_diffusion(
        labelled, tiny_config(), tmp_path, seed=0, train_config=config, max_steps=5, progress=False
    )
    assert result.step == 5
    start = json.loads((tmp_path / "train_log.jsonl").read_text().splitlines()[0])
    assert start["train"]["real_share"] == 0.9


def test_the_checkpoint_records_what_it_was_fine_tuned_from_across_resumes(tmp_path, chairs):
    from splice_neural.diffusion.checkpoint import read_diffusion_config

    kwargs = dict(train_config=FAST, progress=False)
    first, second = tmp_path / "first", tmp_path / "second"
    train_diffusion(chairs, tiny_config(), tmp_path / "base", max_steps=2, **kwargs)
    assert "init_from" not in read_diffusion_config(tmp_path / "base")[1]
    train_diffusion(chairs, tiny_config(), first, max_steps=3, init_from=tmp_path / "base", **kwargs)
    train_diffusion(chairs, tiny_config(), second, max_steps=2, init_from=first, **kwargs)
    train_diffusion(chairs, tiny_config(), second, max_steps=4, **kwargs)  # a resume
    train_diffusion(chairs, tiny_config(), second, max_steps=5, **kwargs)  # and a resume of a resume
    lineage = read_diffusion_config(second)[1]["init_from"]
    assert lineage["checkpoint"] == str(first) and lineage["step"] == 3
    assert lineage["init_from"]["checkpoint"] == str(tmp_path / "base") and lineage["init_from"]["step"] == 2
