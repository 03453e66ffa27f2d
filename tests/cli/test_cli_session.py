import json

import pytest

from splice_apps.cli.main import main
from splice_core.params import parse_params, parse_value
from splice_core.plugins import DISABLE_AUTOLOAD_ENV


@pytest.fixture(autouse=True)
def no_autoload(monkeypatch):
    monkeypatch.setenv(DISABLE_AUTOLOAD_ENV, "1")


def test_parse_values():
    assert parse_value("0,0.1,0") == [0, 0.1, 0]
    assert parse_value("[1, 2]") == [1, 2]
    assert parse_value("leg") == "leg"
    assert parse_value("leg,3") == ["leg", 3]
    assert parse_params(["parts=leg", "offset=0,1,0"]) == {"parts": "leg", "offset": [0, 1, 0]}
    with pytest.raises(ValueError, match="NAME=VALUE"):
        parse_params(["offset"])


def test_session_workflow(tmp_path, capsys):
    s = str(tmp_path / "s.npz")
    assert main(["new", s]) == 0
    assert main(["edit", s, "move", "-p", "parts=leg", "-p", "offset=0,0.1,0"]) == 0
    assert main(["edit", s, "rotate", "-p", "parts=back", "-p", "axis=1,0,0", "-p", "degrees=10"]) == 0
    assert main(["undo", s]) == 0
    capsys.readouterr()
    assert main(["history", s, "--json"]) == 0
    history = json.loads(capsys.readouterr().out)
    assert history["cursor"] == 1 and [e["applied"] for e in history["entries"]] == [True, False]
    assert main(["redo", s]) == 0 and main(["replay", s]) == 0
    assert main(["history", s]) == 0
    assert "step 2: rotate" in capsys.readouterr().out


def test_mix_with_reference_file(tmp_path):
    s, donor = str(tmp_path / "s.npz"), str(tmp_path / "d.npz")
    assert main(["new", s]) == 0 and main(["new", donor]) == 0
    assert main(["edit", s, "mix", "--reference", f"other={donor}", "-p", "source=other", "-p", "take=back"]) == 0


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["edit", "{s}", "move", "-p", "parts=99", "-p", "offset=0,1,0"], "part index 99 out of range"),
        (["edit", "{s}", "move", "-p", "parts=leg", "-p", "offset=0,nan,0"], "offset: must be finite"),
        (["edit", "{s}", "warp", "-p", "parts=0"], "unknown op 'warp'"),
        (["edit", "{s}", "move", "-p", "parts=wheel", "-p", "offset=0,1,0"], "no valid part is labelled 'wheel'"),
        (["undo", "{s}"], "nothing to undo"),
        (["history", "{missing}"], "no such file"),
        (["history", "{junk}"], "not a readable SPLICE file"),
    ],
)
def test_errors_exit_nonzero_with_one_line_and_keep_the_file(tmp_path, capsys, args, message):
    s = tmp_path / "s.npz"
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"\x00" * 10)
    assert main(["new", str(s)]) == 0
    before = s.read_bytes()
    capsys.readouterr()
    args = [a.format(s=s, missing=tmp_path / "missing.npz", junk=junk) for a in args]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err
    assert s.read_bytes() == before


def test_new_refuses_to_overwrite(tmp_path, capsys):
    s = str(tmp_path / "s.npz")
    assert main(["new", s]) == 0
    assert main(["new", s]) == 2
    assert "--force" in capsys.readouterr().err


def test_demo_writes_session_and_shapes(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path / "demo"), "--no-mesh"]) == 0
    assert (tmp_path / "demo" / "demo.session.npz").is_file() and (tmp_path / "demo" / "after.shape.npz").is_file()
    assert main(["replay", str(tmp_path / "demo" / "demo.session.npz")]) == 0


def test_ops_lists_builtins_with_parameters(capsys):
    assert main(["ops"]) == 0
    out = capsys.readouterr().out
    for name in ("move", "rotate", "scale", "copy", "delete", "mix", "refine"):
        assert f"{name}  (splice_ops)" in out
    assert "quaternion" in out and "fit" in out


def test_refine_without_a_diffusion_checkpoint_fails_cleanly(tmp_path, capsys):
    s = tmp_path / "s.npz"
    assert main(["new", str(s)]) == 0
    before = s.read_bytes()
    assert main(["edit", str(s), "refine", "--diffusion", str(tmp_path / "none")]) == 2
    assert "needs a diffusion checkpoint" in capsys.readouterr().err
    assert s.read_bytes() == before


def test_replay_loads_the_diffusion_model_a_refine_step_needs(tmp_path, capsys):
    s = str(tmp_path / "s.npz")
    assert main(["new", s]) == 0
    assert main(["refine", s, "-t", "5", "--steps", "2"]) == 0  # the bundled diffusion model
    capsys.readouterr()
    assert main(["replay", s]) == 0
    assert "reproduces the recorded shape exactly" in capsys.readouterr().out
    assert main(["replay", s, "--diffusion", str(tmp_path / "none")]) == 2
    assert "refine needs a diffusion checkpoint" in capsys.readouterr().err


def test_undo_needs_at_least_one_step(tmp_path, capsys):
    s = str(tmp_path / "s.npz")
    assert main(["new", s]) == 0
    assert main(["undo", s, "-n", "0"]) == 2
    assert ">= 1" in capsys.readouterr().err
