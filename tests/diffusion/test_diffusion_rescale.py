import numpy as np
import torch

from splice_core.geometry import PACKED_LAYOUT, PACKED_SIZE
from splice_neural.diffusion import DiffusionConfig, TokenScaling, random_shape_scale, token_layout
from tests.diffusion.diffusion_helpers import LATENT, tiny_config


def _arrays(rng, n=3, p=5):
    z = (3.0 * rng.standard_normal((n, p, LATENT))).astype(np.float32)
    g = rng.standard_normal((n, p, PACKED_SIZE)).astype(np.float32)
    valid = rng.random((n, p)) < 0.6
    return z, g, valid


def test_layout_names_every_column_once():
    layout = token_layout(LATENT)
    covered = np.zeros(1 + PACKED_SIZE + LATENT, dtype=int)
    for name in ("valid", "center", "radii", "rotation", "z"):
        covered[layout[name]] += 1
    assert (covered == 1).all()
    for name, part in PACKED_LAYOUT.items():
        assert layout[name].stop - layout[name].start == part.stop - part.start


def test_round_trip_is_exact_for_float32_inputs():
    scaling = TokenScaling.from_config(tiny_config(z_std=1.7, radii_encoding="linear"))
    z, g, valid = _arrays(np.random.default_rng(0))
    z2, g2, valid2 = scaling.from_tokens(scaling.to_tokens(z, g, valid))
    assert np.array_equal(z2, z)
    assert np.array_equal(g2.astype(np.float32), g)
    assert np.array_equal(valid2, valid)


def test_round_trip_float64_within_one_ulp():
    scaling = TokenScaling.from_config(tiny_config(radii_encoding="linear"))
    rng = np.random.default_rng(1)
    g = rng.standard_normal((4, PACKED_SIZE))
    _, g2, _ = scaling.from_tokens(scaling.to_tokens(np.zeros((4, LATENT)), g, np.ones(4, bool)))
    np.testing.assert_allclose(g2, g, rtol=4e-16, atol=0)


def test_paper_scales():
    config = DiffusionConfig(
        latent_dim=LATENT, z_std=None, validity_scale=0.01, radii_encoding="linear", radii_scale=5.0, z_scale=0.1
    )
    scaling = TokenScaling.from_config(config)
    layout = scaling.layout
    z = np.ones((2, LATENT))
    g = np.ones((2, PACKED_SIZE))
    tokens = scaling.to_tokens(z, g, np.array([True, False]))
    assert tokens[0, layout["valid"]][0] == 0.01 and tokens[1, layout["valid"]][0] == -0.01
    assert np.all(tokens[:, layout["center"]] == 5.0)
    assert np.all(tokens[:, layout["radii"]] == 5.0)
    assert np.all(tokens[:, layout["rotation"]] == 1.0)
    assert np.allclose(tokens[:, layout["z"]], 0.1)


def test_random_shape_scale_touches_only_centres_and_radii_of_chosen_tokens():
    layout = token_layout(LATENT)
    tokens = torch.randn(2, 3, 1 + PACKED_SIZE + LATENT)
    factors = torch.tensor([[2.0, 1.0, 1.0], [0.5, 0.5, 1.0]])
    out = random_shape_scale(tokens, factors, LATENT)
    for name in ("valid", "rotation", "z"):
        assert torch.equal(out[..., layout[name]], tokens[..., layout[name]])
    for name in ("center", "radii"):
        assert torch.allclose(out[..., layout[name]], tokens[..., layout[name]] * factors[..., None])
    per_shape = random_shape_scale(tokens.numpy(), np.array([2.0, 3.0]), LATENT)
    assert np.allclose(per_shape[1][:, layout["center"]], 3.0 * tokens.numpy()[1][:, layout["center"]])


def _positive_radii(g, rng):
    g = g.astype(np.float64).copy()
    g[..., PACKED_LAYOUT["radii"]] = np.exp(rng.uniform(-6.0, -0.5, g[..., PACKED_LAYOUT["radii"]].shape))
    return g


def test_log_radii_round_trip():
    scaling = TokenScaling.from_config(
        tiny_config(radii_encoding="log", log_radius_mean=-3.2, log_radius_std=0.9, radii_scale=1.0)
    )
    rng = np.random.default_rng(2)
    z, g, valid = _arrays(rng)
    g = _positive_radii(g, rng)
    z2, g2, valid2 = scaling.from_tokens(scaling.to_tokens(z, g, valid))
    np.testing.assert_allclose(g2, g, rtol=1e-12, atol=1e-15)
    assert np.array_equal(z2, z) and np.array_equal(valid2, valid)
    radii = scaling.to_tokens(z, g, valid)[..., token_layout(LATENT)["radii"]]
    np.testing.assert_allclose(radii, (np.log(g[..., PACKED_LAYOUT["radii"]]) + 3.2) / 0.9, rtol=1e-12)


def test_scale_shapes_matches_scaling_the_shape_in_both_encodings():
    rng = np.random.default_rng(3)
    z, g, valid = _arrays(rng, n=2)
    g = _positive_radii(g, rng)
    factors = np.array([0.8, 1.25])
    scaled = g.copy()
    for key in ("center", "radii"):
        scaled[..., PACKED_LAYOUT[key]] *= factors[:, None, None]
    for overrides in ({}, {"radii_encoding": "log", "log_radius_mean": -3.0, "log_radius_std": 1.1}):
        scaling = TokenScaling.from_config(tiny_config(**overrides))
        tokens = torch.from_numpy(scaling.to_tokens(z, g, valid))
        per_token = torch.from_numpy(factors)[:, None].expand(-1, g.shape[1])
        out = scaling.scale_shapes(tokens, per_token).numpy()
        np.testing.assert_allclose(out, scaling.to_tokens(z, scaled, valid), rtol=1e-9, atol=1e-12)


def test_checkpoints_from_before_the_new_fields_keep_their_meaning():
    old = {k: v for k, v in tiny_config().to_dict().items() if k not in ("prediction", "radii_encoding")}
    config = DiffusionConfig.from_dict(old)
    assert config.prediction == "epsilon" and config.radii_encoding == "linear"
    assert DiffusionConfig.from_dict(tiny_config().to_dict()) == tiny_config()
