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
import trimesh

from splice_apps.server import EditorApp, EditorServer
from splice_apps.server.mesh_import import MeshImporter
from splice_backends.proxy import GaussianBoxBackend
from splice_core.samples import geometric_chair
from tests.tiny_models import tiny_model

E2E_DIR = Path(__file__).parent / "e2e"
SCRIPT = E2E_DIR / "editor.e2e.mjs"
#: The browser script gives up after this; the subprocess is killed a little later.
SCRIPT_TIMEOUT_S = 150
#: The mesh the browser imports: a seat and one group of four legs, five parts once split.
STOOL_PARTS = 5


def write_stool_obj(path: Path) -> Path:
    """An OBJ with a ``g seat`` box and a ``g legs`` group of four boxes."""
    vertices, lines = [], []
    seat = [((0.0, 0.05, 0.0), (0.5, 0.06, 0.5))]
    legs = [((x, -0.2, z), (0.05, 0.4, 0.05)) for x in (-0.2, 0.2) for z in (-0.2, 0.2)]
    for name, boxes in (("seat", seat), ("legs", legs)):
        lines.append(f"g {name}")
        for centre, extents in boxes:
            box = trimesh.creation.box(extents=extents).apply_translation(centre)
            base = len(vertices)
            vertices += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in box.vertices]
            lines += [f"f {a + 1 + base} {b + 1 + base} {c + 1 + base}" for a, b, c in box.faces]
    path.write_text("\n".join(vertices + lines) + "\n")
    return path


def chromium_path() -> str | None:
    found = os.environ.get("CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")
    return found if found and Path(found).exists() else None


@pytest.mark.skipif(chromium_path() is None, reason="Chromium is not installed (apt-get install chromium)")
def test_select_drag_undo_interpolate_attention_and_import_in_a_real_browser(make_state, tmp_path):
    node = shutil.which("node")
    assert node, "Node.js is needed to drive Chromium (apt-get install nodejs npm)"
    assert (E2E_DIR / "node_modules" / "playwright-core").is_dir(), f"run: npm ci --prefix {E2E_DIR}"
    # A preview decoder (a softer box proxy): the page shows its mesh first, then the final one.
    state = make_state(resolution=64, preview_backend=GaussianBoxBackend(width=0.05), preview_label="soft boxes")
    shots = tmp_path / "screenshots"
    (tmp_path / "uploads").mkdir()
    stool = write_stool_obj(tmp_path / "uploads" / "stool.obj")
    importer = MeshImporter(lambda: tiny_model(seed=3))
    timeout_ms = str(SCRIPT_TIMEOUT_S * 1000)
    with EditorServer(EditorApp(state, importer=importer), port=0) as server:
        command = [node, str(SCRIPT), "--url", server.url, "--out", str(shots), "--timeout", timeout_ms]
        command += ["--import", str(stool), "--import-parts", str(STOOL_PARTS), "--expect-preview"]
        completed = subprocess.run(
            command,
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
        "imported",
    ]
    for shot in result["screenshots"]:
        assert Path(shot).stat().st_size > 10_000
    # The import opened a new session beside the old one, saved, with the file's parts;
    # the old session's shape (one slider edit applied) stayed as a mix source.
    assert state.session_path == tmp_path / "stool.session.npz" and state.session_path.is_file()
    assert len(state.shape) == STOOL_PARTS and len(state.editor.history.entries) == 0
    assert float(state.shape.metadata["fit_budget_seconds"]) == 0.5
    references = state.editor.references
    assert "sample-chair" in references and references["original"] is state.shape
    edited = references["edit"]
    assert len(edited) == len(geometric_chair()) and edited != geometric_chair()
