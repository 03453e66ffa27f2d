"""``splice interpolate A B`` and the ``interpolate`` edit from the command line."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from splice_apps.cli.main import main
from splice_core.editor import Editor
from splice_core.file_format import load_shape, save_shape
from splice_core.op import OpContext
from splice_core.plugins import DISABLE_AUTOLOAD_ENV
from splice_core.samples import sample_shape
from splice_ops import MoveOp, ScaleOp


@pytest.fixture(autouse=True)
def no_autoload(monkeypatch, one_torch_thread):
    monkeypatch.setenv(DISABLE_AUTOLOAD_ENV, "1")


@pytest.fixture
def two_shapes(tmp_path) -> tuple[Path, Path]:
    """The bundled chair, and the same chair with longer legs and a raised seat."""
    chair = sample_shape("chair")
    other = ScaleOp(parts="leg", factors=(1, 1.4, 1)).apply(chair, OpContext())
    other = MoveOp(parts="seat", offset=(0, 0.05, 0)).apply(other, OpContext())
    a, b = tmp_path / "a.shape.npz", tmp_path / "b.shape.npz"
    save_shape(chair, a)
    save_shape(other, b)
    return a, b


def test_interpolate_writes_steps_plus_one_shapes_and_a_strip(tmp_path, two_shapes, capsys):
    a, b = two_shapes
    out = tmp_path / "between"
    argv = ["interpolate", str(a), str(b), "--out", str(out), "--steps", "4", "--backend", "proxy"]
    assert main([*argv, "--resolution", "24", "--size", "48"]) == 0
    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    files = sorted(out.glob("step-*.shape.npz"))
    assert [f.name for f in files] == [f"step-{k:02d}.shape.npz" for k in range(5)]
    assert report["shapes"] == [str(f) for f in files] and report["fading_parts"] == 0
    first, middle, last = load_shape(files[0]), load_shape(files[2]), load_shape(files[4])
    assert first == load_shape(a).with_metadata(interpolation_t="0.0")
    seat = first.labels.index("seat")
    np.testing.assert_allclose(middle[seat].g.center, first[seat].g.center + [0, 0.025, 0], atol=1e-12)
    assert all(p.g == q.g for p, q in zip(last, load_shape(b), strict=True))
    image = np.asarray(Image.open(out / "strip.png"))
    assert report["picture"] == str(out / "strip.png")
    assert image.shape[0] == 48 and image.shape[1] == 5 * 48 + 4 * 8 and image.std() > 0


def test_interpolate_refuses_bad_input_and_writes_nothing(tmp_path, two_shapes, capsys):
    a, b = two_shapes
    out = tmp_path / "between"
    assert main(["interpolate", str(a), str(b), "--out", str(out), "--steps", "0", "--no-picture"]) == 2
    assert "steps: expected a whole number" in capsys.readouterr().err and not out.exists()
    assert main(["interpolate", str(a), str(tmp_path / "missing.npz"), "--out", str(out)]) == 2
    assert not out.exists()
    assert main(["interpolate", str(a), str(b), "--out", str(out), "--steps", "2", "--no-picture"]) == 0
    assert len(list(out.glob("*.shape.npz"))) == 3 and not (out / "strip.png").exists()


def test_an_interpolate_edit_replays_from_the_session_file(tmp_path, two_shapes, capsys):
    _, b = two_shapes
    session = str(tmp_path / "s.npz")
    assert main(["new", session]) == 0
    edit = ["edit", session, "interpolate", "--reference", f"tall={b}", "-p", "source=tall"]
    assert main([*edit, "-p", "parts=leg", "-p", "t=0.5", "-p", "pose=true"]) == 0
    assert main([*edit, "-p", "parts=seat", "-p", "t=1.5"]) == 2
    assert "t: must lie in [0, 1]" in capsys.readouterr().err
    assert main(["replay", session]) == 0
    editor = Editor.open(session)
    assert len(editor.history.entries) == 1 and editor.history.entries[0].op == "interpolate"
    assert "tall" in editor.history.entries[0].references
