"""``--precision`` and ``--backend onnx`` on every command that decodes."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from splice_apps.cli.arguments import DEFAULT_PRECISION
from splice_apps.cli.main import build_parser, main
from splice_apps.server import build_backend
from splice_core.file_format import save_shape
from splice_neural.model.checkpoint import save_checkpoint
from splice_neural.train.config import TrainConfig
from tests.strategies import DIM_Z, small_chair
from tests.tiny_models import tiny_model

#: Each decoding command with its required arguments.
COMMANDS = {
    "decode": ["decode", "s.npz", "--out", "m.glb"],
    "export": ["export", "s.npz", "--out", "m.obj"],
    "render": ["render", "s.npz", "--out", "p.png"],
    "serve": ["serve"],
    "interpolate": ["interpolate", "a.npz", "b.npz", "--out", "folder"],
}


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> tuple[Path, Path]:
    """A tiny checkpoint (unmeasured, so ``auto`` is fp32) and a shape it can decode."""
    folder = tmp_path_factory.mktemp("precision")
    model = tiny_model(seed=6, latent_dim=DIM_Z, attention_local_features=True)
    save_checkpoint(model, TrainConfig(model=model.config), folder / "ckpt")
    return folder / "ckpt", save_shape(small_chair(), folder / "chair.shape.npz")


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_the_flag_parses_everywhere(command):
    parser = build_parser()
    assert parser.parse_args(COMMANDS[command]).precision == DEFAULT_PRECISION
    for precision in ("fp32", "bf16", "auto"):
        assert parser.parse_args([*COMMANDS[command], "--precision", precision]).precision == precision


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_the_help_names_the_precisions(command, capsys):
    with pytest.raises(SystemExit) as exit_info:
        build_parser().parse_args([command, "--help"])
    assert exit_info.value.code == 0
    out = " ".join(capsys.readouterr().out.split())  # help lines wrap anywhere
    assert "--precision {fp32,bf16,auto}" in out and "0.1% of grid" in out and "onnx" in out


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_an_unknown_precision_is_refused_with_the_choices(command, capsys):
    with pytest.raises(SystemExit) as exit_info:
        build_parser().parse_args([*COMMANDS[command], "--precision", "fp16"])
    assert exit_info.value.code == 2
    assert "invalid choice: 'fp16'" in capsys.readouterr().err


@pytest.mark.parametrize(("backend", "precision"), [("eager", "bf16"), ("torchscript", "auto"), ("onnx", "fp32")])
def test_decode_with_backend_and_precision(files, tmp_path, capsys, backend, precision):
    if backend == "onnx":
        pytest.importorskip("onnxruntime")
    checkpoint, shape = files
    out = tmp_path / "chair.glb"
    argv = ["decode", str(shape), "--out", str(out), "--checkpoint", str(checkpoint), "--resolution", "16"]
    assert main([*argv, "--backend", backend, "--precision", precision]) == 0
    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert report["faces"] >= 0 and out.is_file()


def test_onnx_in_bf16_is_a_clear_error(files, tmp_path, capsys):
    pytest.importorskip("onnxruntime")
    checkpoint, shape = files
    argv = ["decode", str(shape), "--out", str(tmp_path / "m.glb"), "--checkpoint", str(checkpoint)]
    assert main([*argv, "--backend", "onnx", "--precision", "bf16"]) == 2
    assert "fp32 only" in capsys.readouterr().err


def test_serve_builds_its_backend_at_the_asked_precision(files):
    checkpoint, _ = files
    choice = build_backend("eager", latent_dim=DIM_Z, checkpoint=checkpoint, device="cpu", precision="bf16")
    assert choice.backend.precision == "bf16" and choice.label == "eager bf16 · checkpoint"
    choice = build_backend("eager", latent_dim=DIM_Z, checkpoint=checkpoint, device="cpu", precision="auto")
    assert choice.backend.precision == "fp32" and choice.label == "eager · checkpoint"  # unmeasured checkpoint
    assert build_backend("proxy", latent_dim=DIM_Z, precision="bf16").backend.name == "proxy"
