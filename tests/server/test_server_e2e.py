"""The browser editor end to end, in real headless Chromium driven by playwright-core (Node).

Skips only when Chromium is not installed. Needs Node.js and ``npm ci`` in
``tests/server/e2e`` (it fails, saying so, when those are missing). The server runs on a
free loopback port in this process and is stopped by the test; the browser script has
its own hard timeout and the subprocess another.
"""

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

from splice_apps.server import EditorApp, EditorServer

E2E_DIR = Path(__file__).parent / "e2e"
SCRIPT = E2E_DIR / "editor.e2e.mjs"
#: The browser script gives up after this; the subprocess is killed a little later.
SCRIPT_TIMEOUT_S = 150


def chromium_path() -> str | None:
    found = os.environ.get("CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")
    return found if found and Path(found).exists() else None


@pytest.mark.skipif(chromium_path() is None, reason="Chromium is not installed (apt-get install chromium)")
def test_select_drag_undo_interpolate_and_attention_in_a_real_browser(make_state, tmp_path):
    node = shutil.which("node")
    assert node, "Node.js is needed to drive Chromium (apt-get install nodejs npm)"
    assert (E2E_DIR / "node_modules" / "playwright-core").is_dir(), f"run: npm ci --prefix {E2E_DIR}"
    state = make_state(resolution=64)
    shots = tmp_path / "screenshots"
    with EditorServer(EditorApp(state), port=0) as server:
        completed = subprocess.run(
            [node, str(SCRIPT), "--url", server.url, "--out", str(shots), "--timeout", str(SCRIPT_TIMEOUT_S * 1000)],
            capture_output=True,
            text=True,
            timeout=SCRIPT_TIMEOUT_S + 30,
            env={**os.environ, "CHROMIUM": chromium_path()},
            cwd=E2E_DIR,
        )
    lines = [line for line in completed.stdout.splitlines() if line.startswith("{")]
    assert lines, f"no result from the browser script (exit {completed.returncode}): {completed.stderr[-2000:]}"
    result = json.loads(lines[-1])
    assert result["ok"], f"{result.get('error')}\nsteps: {result['steps']}"
    assert completed.returncode == 0
    assert [step["name"] for step in result["steps"]] == [
        "loaded",
        "selected",
        "moved",
        "undone",
        "interpolated",
        "attention",
    ]
    for shot in result["screenshots"]:
        assert Path(shot).stat().st_size > 10_000
    # The browser's edits reached the server's editor: the move undone, then one slider
    # edit (two releases) in its place.
    history = state.editor.history
    assert [entry.op for entry in history.entries] == ["interpolate"] and history.cursor == 1
    assert "sample-chair" in state.editor.references
