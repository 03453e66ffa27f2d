"""The attention view: per-vertex attention to a part, its heat scale, and ``splice render --attention``."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from PIL import Image

from splice_apps.cli.main import main
from splice_backends.proxy import GaussianBoxBackend
from splice_core.errors import InvalidValueError
from splice_core.file_format import save_shape
from splice_core.samples import geometric_chair
from splice_neural.meshing.attention import attention_mesh, parts_attention, vertex_attention
from splice_neural.meshing.heat_scale import HEAT_STOPS, heat_colors, heat_stops_hex
from splice_neural.model.checkpoint import save_checkpoint
from splice_neural.render.colour_bar import BAR_STRIP, with_colour_bar
from splice_neural.train.config import TrainConfig
from tests.tiny_models import tiny_model


def test_heat_scale_ends_and_middle():
    colors = heat_colors(np.array([0.0, 1.0, 0.5, -3.0, 7.0, np.nan]))
    assert colors.dtype == np.uint8 and colors.shape == (6, 4) and (colors[:, 3] == 255).all()
    np.testing.assert_array_equal(colors[0, :3], HEAT_STOPS[0])
    np.testing.assert_array_equal(colors[1, :3], HEAT_STOPS[-1])
    np.testing.assert_array_equal(colors[2, :3], HEAT_STOPS[len(HEAT_STOPS) // 2])
    np.testing.assert_array_equal(colors[3], colors[0])  # clipped
    np.testing.assert_array_equal(colors[4], colors[1])
    np.testing.assert_array_equal(colors[5], colors[0])  # NaN drawn as 0
    assert heat_stops_hex()[0] == "#440154" and len(heat_stops_hex()) == len(HEAT_STOPS)


def test_vertex_attention_reads_the_decoders_weights_per_part():
    shape = geometric_chair()
    back = shape[1].g
    vertices = np.array([back.center, shape[0].g.center, [0.0, -0.5, 0.5]])
    weights = vertex_attention(GaussianBoxBackend().field(shape), vertices)
    assert weights.shape == (3, len(shape))
    np.testing.assert_allclose(weights.sum(axis=1), 1.0, atol=1e-5)
    assert weights[0, 1] > 0.99 and weights[1, 0] > 0.99
    legs = [i for i, p in enumerate(shape.parts) if p.label == "leg"]
    both = parts_attention(weights, legs)
    np.testing.assert_allclose(both, weights[:, legs].sum(axis=1), atol=1e-6)
    with pytest.raises(InvalidValueError, match="not among"):
        parts_attention(weights, [len(shape)])
    with pytest.raises(InvalidValueError, match="no attention"):
        vertex_attention(lambda points: (np.zeros(len(points), np.float32), None), vertices)


def test_attention_mesh_colours_vertices_on_the_scale():
    mesh = trimesh.creation.box()
    values = np.linspace(0.0, 1.0, len(mesh.vertices))
    coloured = attention_mesh(mesh, values)
    np.testing.assert_array_equal(coloured.visual.vertex_colors, heat_colors(values))
    assert coloured is not mesh and len(coloured.faces) == len(mesh.faces)
    with pytest.raises(InvalidValueError, match="weights for"):
        attention_mesh(mesh, values[:-1])


def test_colour_bar_adds_a_labelled_strip():
    image = np.full((120, 100, 3), 255, np.uint8)
    out = with_colour_bar(image, "attention: back #1")
    assert out.shape == (120, 100 + BAR_STRIP, 3)
    np.testing.assert_array_equal(out[:, :100], image)
    column = out[:, 100 + 20]  # through the middle of the bar
    rows = [k for k, rgb in enumerate(column) if (rgb == HEAT_STOPS[-1]).all()]
    lows = [k for k, rgb in enumerate(column) if (rgb == HEAT_STOPS[0]).all()]
    assert rows and lows and max(rows) < min(lows)  # 1 (yellow) above 0 (dark purple)


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    model = tiny_model(seed=4)
    directory = tmp_path_factory.mktemp("ckpt")
    save_checkpoint(model, TrainConfig(model=model.config), directory)
    return directory


def _render(shape_file, out, checkpoint, *extra):
    argv = [
        "render",
        str(shape_file),
        "--out",
        str(out),
        "--backend",
        "proxy",
        "--checkpoint",
        str(checkpoint),
        "--resolution",
        "32",
        "--size",
        "96",
        *extra,
    ]
    return main(argv)


def test_render_attention_draws_the_part_as_a_heat_map(checkpoint, tmp_path):
    shape_file = tmp_path / "chair.shape.npz"
    save_shape(geometric_chair(), shape_file)
    plain, back, seat = tmp_path / "plain.png", tmp_path / "back.png", tmp_path / "seat.png"
    assert _render(shape_file, plain, checkpoint) == 0
    assert _render(shape_file, back, checkpoint, "--attention", "back") == 0
    assert _render(shape_file, seat, checkpoint, "--attention", "0") == 0  # by index: the seat
    pictures = {p.name: np.asarray(Image.open(p).convert("RGB")) for p in (plain, back, seat)}
    assert pictures["plain.png"].shape == (96, 96, 3)
    assert pictures["back.png"].shape == (96, 96 + BAR_STRIP, 3)  # the colour bar beside it
    assert not np.array_equal(pictures["back.png"], pictures["seat.png"])
    assert (
        _render(shape_file, tmp_path / "legs.png", checkpoint, "--attention", "leg", "--before", str(shape_file)) == 0
    )
    assert np.asarray(Image.open(tmp_path / "legs.png")).shape[1] > 2 * 96 + BAR_STRIP
    assert _render(shape_file, tmp_path / "x.png", checkpoint, "--attention", "wing") == 2
