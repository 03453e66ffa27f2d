import argparse

import attrs
import pytest

from splice_apps.cli import cmd_generate
from splice_core.errors import InvalidValueError
from splice_core.file_format import load_shape, save_shape
from splice_neural.diffusion import save_shape_set


def _run(argv):
    parser = argparse.ArgumentParser(prog="splice")
    cmd_generate.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(argv)
    return args.func(args)


def test_train_then_generate(tmp_path, chairs):
    data = save_shape_set(chairs, tmp_path / "encoded.npz")
    ckpt = tmp_path / "ckpt"
    tiny = ["--width", "32", "--layers", "1", "--heads", "4", "--max-parts", "12", "--threads", "1"]
    assert (
        _run(["diffusion-train", "--data", str(data), "--out", str(ckpt), "--steps", "3", "--no-progress", *tiny]) == 0
    )
    assert (ckpt / "weights.safetensors").is_file() and (ckpt / "train_log.jsonl").is_file()

    out = tmp_path / "gen.shape.npz"
    assert (
        _run(["generate", "--checkpoint", str(ckpt), "--out", str(out), "--n", "2", "--steps", "4", "--tries", "1"])
        == 0
    )
    assert load_shape(tmp_path / "gen-000.shape.npz").n_valid >= 1
    assert load_shape(tmp_path / "gen-001.shape.npz").n_valid >= 1

    source = save_shape(chairs[0], tmp_path / "chair.shape.npz")
    done = tmp_path / "done.shape.npz"
    _run(["generate", "--checkpoint", str(ckpt), "--out", str(done), "--complete", str(source), "--keep", "seat,back"])
    completed = load_shape(done)
    assert completed.parts[:2] == chairs[0].parts[:2]
    _run(["generate", "--checkpoint", str(ckpt), "--out", str(done), "--structure", str(source), "--steps", "3"])
    assert [p.g for p in load_shape(done).parts] == [p.g for p in chairs[0].parts]


def test_conditioned_training_and_generation_by_category(tmp_path, chairs):
    shapes = [c.with_metadata(category=("chair", "table")[i % 2]) for i, c in enumerate(chairs)]
    data = save_shape_set(shapes, tmp_path / "encoded.npz")
    ckpt = tmp_path / "ckpt"
    tiny = ["--width", "32", "--layers", "1", "--heads", "4", "--max-parts", "12", "--threads", "1"]
    train = ["diffusion-train", "--data", str(data), "--out", str(ckpt), "--steps", "3", "--no-progress", *tiny]
    assert _run([*train, "--conditioned", "--prediction", "preconditioned"]) == 0
    out = tmp_path / "table.shape.npz"
    table = ["generate", "--checkpoint", str(ckpt), "--out", str(out), "--steps", "3", "--category", "table"]
    assert _run([*table, "--tries", "1"]) == 0
    assert load_shape(out).metadata["category"] == "table"
    unguided = tmp_path / "plain.shape.npz"
    plain = ["generate", "--checkpoint", str(ckpt), "--out", str(unguided), "--steps", "3", "--category", "table"]
    plain += ["--tries", "1"]
    assert _run([*plain, "--guidance", "1"]) == 0  # the guided default is tested on a random model
    with pytest.raises(InvalidValueError, match="guidance"):
        _run([*plain, "--guidance", "0"])
    with pytest.raises(InvalidValueError, match="--guidance is for"):
        _run(["generate", "--checkpoint", str(ckpt), "--out", str(out), "--structure", str(out), "--guidance", "2"])
    with pytest.raises(InvalidValueError, match="unknown category 'lamp'"):
        _run(["generate", "--checkpoint", str(ckpt), "--out", str(out), "--category", "lamp", "--tries", "1"])
    bare = save_shape_set([attrs.evolve(c, metadata={}) for c in chairs], tmp_path / "bare.npz")
    with pytest.raises(InvalidValueError, match="no training shape has 'category'"):
        _run(["diffusion-train", "--data", str(bare), "--out", str(tmp_path / "c2"), "--steps", "1", "--conditioned"])


def test_fine_tune_from_a_checkpoint_keeps_its_config(tmp_path, chairs):
    from splice_neural.diffusion import load_diffusion

    shapes = [c.with_metadata(category="chair") for c in chairs]
    data = save_shape_set(shapes, tmp_path / "encoded.npz")
    source, tuned = tmp_path / "source", tmp_path / "tuned"
    tiny = ["--width", "32", "--layers", "1", "--heads", "4", "--max-parts", "12", "--threads", "1"]
    common = ["diffusion-train", "--data", str(data), "--steps", "2", "--no-progress"]
    assert _run([*common, "--out", str(source), *tiny, "--conditioned"]) == 0
    assert _run([*common, "--out", str(tuned), "--init", str(source), "--threads", "1"]) == 0
    assert load_diffusion(tuned).config == load_diffusion(source).config
    with pytest.raises(InvalidValueError, match="--init takes the checkpoint's config; drop --width"):
        _run([*common, "--out", str(tmp_path / "x"), "--init", str(source), "--width", "64"])


def test_real_share_reaches_the_training_run(tmp_path, chairs):
    import json

    shapes = [c.with_metadata(category="chair", source="real.npz") for c in chairs[:2]]
    shapes += [c.with_metadata(category="chair", source=f"procedural:chair:{k}") for k, c in enumerate(chairs[2:])]
    data = save_shape_set(shapes, tmp_path / "encoded.npz")
    tiny = ["--width", "32", "--layers", "1", "--heads", "4", "--max-parts", "12", "--threads", "1"]
    common = ["diffusion-train", "--data", str(data), "--steps", "1", "--no-progress", *tiny]
    for given, expected in (("0.7", 0.7), ("chair=1.0,lamp=0.25", {"chair": 1.0, "lamp": 0.25})):
        out = tmp_path / given.replace("=", "_").replace(",", "_")
        assert _run([*common, "--out", str(out), "--real-share", given]) == 0
        start = json.loads((out / "train_log.jsonl").read_text().splitlines()[0])
        assert start["train"]["real_share"] == expected
    with pytest.raises(InvalidValueError, match="real_share"):
        _run([*common, "--out", str(tmp_path / "bad"), "--real-share", "1.5"])
    with pytest.raises(SystemExit):
        _run([*common, "--out", str(tmp_path / "bad2"), "--real-share", "chair=lots"])


def test_clear_errors(tmp_path):
    with pytest.raises(InvalidValueError, match="no diffusion checkpoint"):
        _run(["generate", "--checkpoint", str(tmp_path), "--out", str(tmp_path / "x.shape.npz")])
    with pytest.raises(InvalidValueError, match="--minutes"):
        _run(["diffusion-train", "--synthetic", "4", "--out", str(tmp_path / "c")])
    assert cmd_generate.numbered_path(tmp_path / "a.shape.npz", 3, 5).name == "a-003.shape.npz"


def test_refine_command_is_one_undoable_replayable_edit(tmp_path, chairs):
    from splice_apps.cli.main import main
    from splice_core.editor import Editor

    data = save_shape_set(chairs, tmp_path / "encoded.npz")
    ckpt = tmp_path / "ckpt"
    tiny = ["--width", "32", "--layers", "1", "--heads", "4", "--max-parts", "12", "--threads", "1"]
    train = ["diffusion-train", "--data", str(data), "--out", str(ckpt), "--steps", "2", "--no-progress", *tiny]
    assert _run(train) == 0
    source = save_shape(chairs[0], tmp_path / "chair.shape.npz")
    session = tmp_path / "s.session.npz"
    assert main(["new", str(session), "--shape", str(source)]) == 0
    argv = ["refine", str(session), "-t", "40", "--steps", "4", "--keep-parts", "0", "--diffusion", str(ckpt)]
    assert main(argv) == 0
    editor = Editor.open(session)
    entry = editor.history.entries[-1]
    assert entry.op == "refine" and entry.params["t"] == 40 and editor.history.cursor == 1
    assert entry.params["keep"] == "plausible"  # the default
    assert editor.shape.parts[0] == chairs[0].parts[0]  # held
    assert editor.shape != chairs[0]
    assert main(["undo", str(session)]) == 0
    assert Editor.open(session).shape == chairs[0]
    free = ["refine", str(session), "-t", "40", "--steps", "4", "--free", "--diffusion", str(ckpt)]
    assert main(free) == 0
    assert Editor.open(session).history.entries[-1].params["keep"] == "none"
    assert main(["refine", str(session), "--diffusion", str(tmp_path / "missing")]) == 2


def test_generate_draws_again_what_the_check_refuses(tmp_path, chairs, capsys):
    from splice_neural.model.checkpoint import save_checkpoint
    from tests.tiny_models import tiny_model, tiny_model_config

    data = save_shape_set(chairs, tmp_path / "encoded.npz")
    ckpt = tmp_path / "ckpt"
    tiny = ["--width", "32", "--layers", "1", "--heads", "4", "--max-parts", "12", "--threads", "1"]
    assert (
        _run(["diffusion-train", "--data", str(data), "--out", str(ckpt), "--steps", "2", "--no-progress", *tiny]) == 0
    )
    decoder = save_checkpoint(tiny_model(), tiny_model_config(), tmp_path / "decoder")
    out = tmp_path / "gen.shape.npz"
    base = ["generate", "--checkpoint", str(ckpt), "--out", str(out), "--n", "2", "--steps", "3"]
    assert _run([*base, "--tries", "2", "--check-with", str(decoder)]) == 0
    for index in range(2):
        meta = load_shape(tmp_path / f"gen-00{index}.shape.npz").metadata
        assert meta["check"] in ("passed", "failed")
        assert meta["draws"] in ("1", "2") and (meta["check"] == "passed" or meta["draws"] == "2")
    assert "gen-000.shape.npz" in capsys.readouterr().out
    assert _run([*base, "--tries", "1"]) == 0
    assert "draws" not in load_shape(tmp_path / "gen-000.shape.npz").metadata
    with pytest.raises(InvalidValueError, match="codes of size"):  # the bundled fast decoder reads another size
        _run(base)
    with pytest.raises(InvalidValueError, match="--tries must be >= 1"):
        _run([*base, "--tries", "0"])
    with pytest.raises(InvalidValueError, match="--check-with needs --tries > 1"):
        _run([*base, "--tries", "1", "--check-with", str(decoder)])
    with pytest.raises(InvalidValueError, match="for random shapes"):
        _run([*base, "--structure", str(out), "--tries", "2"])
