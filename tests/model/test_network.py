import attrs
import pytest
import torch

from splice_core.geometry import PACKED_SIZE
from splice_neural.model.config import ModelConfig
from splice_neural.model.network import SpliceModel


@pytest.fixture
def model(tiny_config):
    torch.manual_seed(0)
    return SpliceModel(tiny_config).eval()


def test_split_inference_shapes(model, tiny_config, tiny_inputs):
    voxels, centroids, valid, points = tiny_inputs
    z, g = model.encode(voxels, centroids, valid)
    assert z.shape == (2, 4, tiny_config.latent_dim)
    assert g.shape == (2, 4, PACKED_SIZE) and g.dtype == torch.float32
    h = model.embed(z, g, valid)
    assert h.shape == (2, 4, tiny_config.part_embedding_dim)
    assert tiny_config.part_embedding_dim == tiny_config.embed_dim + PACKED_SIZE
    logits, attention = model.decode(h, valid, points)
    assert logits.shape == (2, 50) and attention.shape == (2, 50, 4)
    torch.testing.assert_close(attention.sum(-1), torch.ones(2, 50))
    assert torch.all(attention[1, :, 3] == 0)
    assert torch.all(g[1, 3] == 0) and torch.all(h[1, 3] == 0)


def test_padding_does_not_change_output(model, tiny_inputs):
    voxels, centroids, valid, points = tiny_inputs
    ref, ref_att = model(voxels[1:, :3], centroids[1:, :3], valid[1:, :3], points[1:])
    padded_voxels = voxels[1:].clone()
    padded_voxels[0, 3] = True  # garbage in the padded slot
    out, att = model(padded_voxels, centroids[1:], valid[1:], points[1:])
    torch.testing.assert_close(out, ref, atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(att[..., :3], ref_att, atol=1e-5, rtol=1e-5)


def test_part_permutation_equivariance(model, tiny_inputs):
    voxels, centroids, valid, points = tiny_inputs
    perm = torch.tensor([2, 0, 3, 1])
    out, att = model(voxels[:1], centroids[:1], valid[:1], points[:1])
    out_p, att_p = model(voxels[:1, perm], centroids[:1, perm], valid[:1, perm], points[:1])
    torch.testing.assert_close(out_p, out, atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(att_p, att[..., perm], atol=1e-5, rtol=1e-5)


def test_points_are_independent(model, tiny_inputs):
    voxels, centroids, valid, points = tiny_inputs
    z, g = model.encode(voxels, centroids, valid)
    h = model.embed(z, g, valid)
    full, full_att = model.decode(h, valid, points)
    first, first_att = model.decode(h, valid, points[:, :7])
    torch.testing.assert_close(first, full[:, :7], atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(first_att, full_att[:, :7], atol=1e-5, rtol=1e-5)


def test_embedding_is_per_part_without_self_attention(model, tiny_inputs):
    voxels, centroids, valid, _ = tiny_inputs
    z, g = model.encode(voxels, centroids, valid)
    h = model.embed(z, g, valid)
    g2 = g.clone()
    g2[0, 1:] += 0.3  # move the other parts
    h2 = model.embed(z, g2, valid)
    torch.testing.assert_close(h2[0, 0], h[0, 0])


def test_self_attention_ablation_mixes_parts(tiny_config, tiny_inputs):
    torch.manual_seed(0)
    model = SpliceModel(attrs.evolve(tiny_config, part_self_attention_layers=1)).eval()
    voxels, centroids, valid, _ = tiny_inputs
    z, g = model.encode(voxels, centroids, valid)
    g2 = g.clone()
    g2[0, 1:] += 0.3
    assert not torch.allclose(model.embed(z, g2, valid)[0, 0], model.embed(z, g, valid)[0, 0])


@pytest.mark.parametrize(
    "change",
    [
        {"pose_input": "raw"},
        {"encoding": "siren"},
        {"attention_readout": "last"},
        {"part_self_attention_layers": 1},
        {"encoder_convs_per_level": 2},
        {"encoder_stem": "conv"},
        {"attention_gaussian_bias": False},
        {"attention_local_features": True},
    ],
)
def test_variants_run_and_backprop(tiny_config, tiny_inputs, change):
    model = SpliceModel(attrs.evolve(tiny_config, **change))
    voxels, centroids, valid, points = tiny_inputs
    logits, attention = model(voxels, centroids, valid, points)
    (logits.mean() + attention.mean()).backward()
    grads = [p.grad for p in model.parameters()]
    assert all(g is not None and torch.isfinite(g).all() for g in grads)


@pytest.mark.filterwarnings("ignore:`torch.jit:DeprecationWarning")
@pytest.mark.parametrize("mode", ["script", "trace"])
def test_torchscript_embed_decode_matches_eager(model, tiny_inputs, mode):
    voxels, centroids, valid, points = tiny_inputs
    z, g = model.encode(voxels, centroids, valid)
    module = model.embed_decode()
    with torch.no_grad():
        eager = module(z, g, valid, points)
        if mode == "script":
            compiled = torch.jit.script(module)
        else:
            compiled = torch.jit.trace(module, (z, g, valid, points), check_trace=False)
        out = compiled(z, g, valid, points)
        # A different number of points and parts than seen while tracing.
        other = compiled(z[:, :3], g[:, :3], valid[:, :3], points[:, :11])
        other_eager = module(z[:, :3], g[:, :3], valid[:, :3], points[:, :11])
    for a, b in zip(out + other, eager + other_eager, strict=True):
        torch.testing.assert_close(a, b, atol=1e-4, rtol=1e-4)
    if mode == "script":
        h = compiled.embed(z, g, valid)
        logits, _ = compiled.decode(h, valid, points)
        torch.testing.assert_close(logits, eager[0], atol=1e-4, rtol=1e-4)


def test_bf16_autocast_keeps_gaussians_float32(model, tiny_inputs):
    voxels, centroids, valid, points = tiny_inputs
    with torch.autocast("cpu", dtype=torch.bfloat16):
        z, g = model.encode(voxels, centroids, valid)
        logits, attention = model.decode(model.embed(z, g, valid), valid, points)
    assert g.dtype == torch.float32
    assert logits.dtype == torch.float32 and attention.dtype == torch.float32
    ref, _ = model(voxels, centroids, valid, points)
    assert (logits - ref).abs().max() < 0.1


def test_config_roundtrip_and_validation(tiny_config):
    assert ModelConfig.from_dict(tiny_config.to_dict()) == tiny_config
    with pytest.raises(ValueError, match="unknown"):
        ModelConfig.from_dict({**tiny_config.to_dict(), "bogus": 1})
    with pytest.raises(ValueError, match="divide"):
        ModelConfig(width=30, heads=8)
    with pytest.raises(ValueError, match="power of two"):
        ModelConfig(voxel_resolution=24)


def test_mahalanobis_distance(model):
    from splice_neural.model.rotation import quaternion_to_matrix

    rotation = quaternion_to_matrix(torch.tensor([[0.9, 0.2, -0.3, 0.1]]))
    g = torch.cat([torch.tensor([[0.1, 0.0, -0.1]]), torch.tensor([[0.2, 0.05, 0.1]]), rotation.reshape(1, 9)], -1)[
        None
    ]
    points = torch.rand(1, 20, 3) - 0.5
    local = (points[0] - g[0, 0, :3]) @ rotation[0] / torch.tensor([0.2, 0.05, 0.1])
    expected = (local**2).sum(-1)
    torch.testing.assert_close(model.decoder.mahalanobis(g, points)[0, :, 0], expected, rtol=1e-5, atol=1e-5)


def test_gaussian_bias_makes_attention_follow_the_part(model, tiny_inputs):
    voxels, centroids, valid, _ = tiny_inputs
    z, g = model.encode(voxels[:1], centroids[:1], valid[:1])
    with torch.no_grad():
        for block in model.decoder.blocks:
            block.attention.bias_weight_raw.fill_(5.0)  # a strong geometric prior
        h = model.embed(z, g, valid[:1])
        _, attention = model.decode(h, valid[:1], g[:, :, :3])  # query each part's centre
    assert torch.equal(attention[0].argmax(-1), torch.arange(4))


@pytest.mark.filterwarnings("ignore:`torch.jit:DeprecationWarning")
def test_torchscript_with_part_frame_features(tiny_config, tiny_inputs):
    model = SpliceModel(attrs.evolve(tiny_config, attention_local_features=True)).eval()
    voxels, centroids, valid, points = tiny_inputs
    z, g = model.encode(voxels, centroids, valid)
    module = model.embed_decode()
    with torch.no_grad():
        eager = module(z, g, valid, points)
        scripted = torch.jit.script(module)(z, g, valid, points)
    for a, b in zip(scripted, eager, strict=True):
        torch.testing.assert_close(a, b, atol=1e-4, rtol=1e-4)


def test_part_embedding_layout_round_trips():
    from splice_core.geometry import PACKED_SIZE
    from splice_neural.model.part_embedding import attach_gaussian, split_gaussian

    features, g = torch.randn(2, 3, 7), torch.randn(2, 3, PACKED_SIZE)
    back_features, back_g = split_gaussian(attach_gaussian(features, g), 7)
    assert torch.equal(back_features, features) and torch.equal(back_g, g)
