"""End to end on the shipped checkpoint: encode a real test shape, edit, decode, mesh, picture."""

from pathlib import Path

import numpy as np
import pytest

from splice_apps.cli.main import main
from splice_core import Editor, sample_shape
from splice_neural.decoding import decode_mesh, default_checkpoint_dir, load_model, make_backend

REAL_CHAIR = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "chair" / "test" / "psb_105.npz"


@pytest.fixture(scope="module")
def model():
    assert (default_checkpoint_dir() / "config.json").is_file(), "the default checkpoint must ship with the package"
    return load_model()


def test_bundled_sample_is_encoded_with_the_checkpoint(model):
    shape = sample_shape("chair")
    assert shape.dim_z == model.config.latent_dim
    assert set(shape.labels) == {"seat", "back", "leg"}


def test_real_shape_encodes_and_decodes_after_edits(model, tmp_path):
    from splice_neural.encoding import encode_file

    shape = encode_file(model, REAL_CHAIR)
    assert len(shape) >= 3 and shape.dim_z == model.config.latent_dim
    backend = make_backend("eager", model=model, device="cpu")
    editor = Editor(shape)
    before = decode_mesh(editor.shape, backend, resolution=64).mesh
    assert len(before.faces) > 0
    editor.apply("move", parts=0, offset=(0.0, 0.1, 0.0))
    editor.apply("rotate", parts=1, axis=(0, 1, 0), degrees=20)
    editor.apply("scale", parts=2, factors=1.2)
    after = decode_mesh(editor.shape, backend, resolution=64).mesh
    assert len(after.faces) > 0
    assert not np.allclose(before.bounds, after.bounds)


def test_cli_demo_writes_meshes_and_picture(model, tmp_path):
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--resolution", "64"]) == 0
    for name in ("before.glb", "after.glb", "before_after.png", "demo.session.npz"):
        assert (out / name).stat().st_size > 0
