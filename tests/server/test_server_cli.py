import argparse
import http.client
import json
import os
import signal

import pytest

from splice_apps.cli import cmd_serve
from splice_apps.server import build_backend
from splice_backends.proxy import GaussianBoxBackend
from splice_core import InvalidValueError, save_shape
from splice_core.samples import geometric_chair
from tests.server.serve_process import start_serve


def parse(*argv):
    parser = argparse.ArgumentParser()
    cmd_serve.register(parser.add_subparsers())
    return parser.parse_args(["serve", *argv])


def test_defaults_bind_localhost():
    args = parse()
    assert (args.target, args.host, args.port) == ("chair", "127.0.0.1", 8080)
    assert (args.resolution, args.backend) == (64, "eager")
    assert args.func is cmd_serve.run
    assert parse("s.npz", "--port", "0", "--backend", "proxy").port == 0


def test_open_target(tmp_path):
    editor, session = cmd_serve.open_target("chair")
    assert len(editor.shape) == 6 and session.name == "chair.session.npz"
    shape_file = save_shape(geometric_chair(), tmp_path / "mine.shape.npz")
    editor, session = cmd_serve.open_target(str(shape_file))
    assert session == tmp_path / "mine.session.npz" and editor.history.cursor == 0
    editor.apply("delete", parts=1)
    session_file = editor.save(tmp_path / "work.session.npz")
    editor, session = cmd_serve.open_target(str(session_file))
    assert session == session_file and editor.history.cursor == 1
    with pytest.raises(InvalidValueError, match="no such file"):
        cmd_serve.open_target(str(tmp_path / "missing.npz"))


def test_without_a_checkpoint_the_backend_is_random_and_says_so_loudly(tmp_path):
    choice = build_backend("eager", latent_dim=128, checkpoint=tmp_path / "no-checkpoint", device="cpu")
    assert "RANDOMLY INITIALISED" in choice.warning and "--backend proxy" in choice.warning
    assert "RANDOM" in choice.label and choice.backend.model.config.latent_dim == 128
    proxy = build_backend("proxy", latent_dim=128)
    assert isinstance(proxy.backend, GaussianBoxBackend) and proxy.warning is None


def test_splice_serve_runs_until_interrupted(tmp_path):
    env = {**os.environ, "SPLICE_DISABLE_PLUGIN_AUTOLOAD": "1", "PYTHONUNBUFFERED": "1"}
    arguments = ["--port", "0", "--backend", "proxy", "--resolution", "16",
                 "--session", str(tmp_path / "s.session.npz"), "--reference", "again=sample:chair",
                 "--no-diffusion"]  # fmt: skip
    process, port, token = start_serve(arguments, env)
    try:
        connection = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
        connection.request("GET", "/api/state", headers={"X-Splice-Token": token})
        state = json.loads(connection.getresponse().read())
        connection.close()
        assert state["backend"].startswith("proxy") and state["resolution"] == 16
        assert {s["name"] for s in state["sources"]} == {"original", "sample-chair", "again"}
        assert state["session_path"] == str(tmp_path / "s.session.npz")
        process.send_signal(signal.SIGINT)
        out, _ = process.communicate(timeout=60)  # generous: CI machines can be very busy
        assert process.returncode == 0 and "stopped" in out
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate(timeout=10)
