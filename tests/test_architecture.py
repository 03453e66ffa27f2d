"""The layering contract (docs/architecture.md), enforced.

* import-linter's contracts in ``pyproject.toml`` hold for the tree, and a deliberately
  wrong import in a scratch copy of the tree breaks them (so the check can fail);
* the editing core works in an interpreter where torch, trimesh and scikit-image
  cannot be imported: geometric edits, undo/redo, files, the ``proxy`` backend, and a
  clear error when a torch backend is asked for.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("splice_core", "splice_ops", "splice_backends", "splice_neural", "splice_apps")
LINT_IMPORTS = shutil.which("lint-imports", path=str(Path(sys.executable).parent))


def _lint(tree: Path) -> subprocess.CompletedProcess:
    assert LINT_IMPORTS, "import-linter is a dev dependency: pip install -e '.[dev]'"
    return subprocess.run(
        [LINT_IMPORTS, "--no-cache", "--no-logo", str(tree / "pyproject.toml")],
        cwd=tree,
        env={"PYTHONPATH": str(tree), "PATH": "/usr/bin:/bin"},
        capture_output=True,
        text=True,
        timeout=300,
    )


def _scratch_tree(tmp_path: Path) -> Path:
    tree = tmp_path / "tree"
    for package in PACKAGES:
        shutil.copytree(
            ROOT / package, tree / package, ignore=shutil.ignore_patterns("assets", "static", "__pycache__")
        )
    shutil.copy(ROOT / "pyproject.toml", tree / "pyproject.toml")
    return tree


def test_import_contracts_hold():
    result = _lint(ROOT)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "0 broken" in result.stdout


@pytest.mark.parametrize(
    ("module", "line", "contract"),
    [
        ("splice_core/scratch_wrong_arrow.py", "import splice_neural.meshing", "Layers"),
        ("splice_core/scratch_torch.py", "def f():\n    import torch\n", "imports no torch"),
        ("splice_ops/scratch_reach.py", "from splice_neural.diffusion import refine", "never reach"),
    ],
)
def test_a_wrong_import_breaks_a_contract(tmp_path, module, line, contract):
    tree = _scratch_tree(tmp_path)
    (tree / module).write_text(line + "\n")
    result = _lint(tree)
    assert result.returncode != 0
    broken = [row for row in result.stdout.splitlines() if row.rstrip().endswith("BROKEN")]
    assert any(contract in row for row in broken), result.stdout


# Runs in a fresh interpreter: a meta-path finder refuses the heavy packages before
# anything imports them, as if they were not installed.
_WITHOUT_HEAVY_PACKAGES = textwrap.dedent(
    """
    import importlib.abc, sys

    class Missing(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in {"torch", "trimesh", "skimage"}:
                raise ModuleNotFoundError(f"No module named {name!r}", name=name)
            return None

    sys.meta_path.insert(0, Missing())

    import numpy as np
    from splice_core import Editor, MissingDependencyError, PluginRegistry, sample_shape

    editor = Editor(sample_shape("chair"))
    before = editor.shape
    editor.apply("move", parts="leg", offset=(0, -0.05, 0))
    editor.apply("rotate", parts="back", axis=(1, 0, 0), degrees=-10, pivot="group")
    editor.apply("scale", parts="seat", factors=(1.2, 1, 1))
    editor.apply("copy", parts="seat", offset=(0, -0.25, 0))
    editor.apply("delete", parts=-1)
    editor.undo()
    editor.redo()
    editor.save(sys.argv[1])
    reopened = Editor.open(sys.argv[1])
    assert len(reopened.history.entries) == 5, reopened.history.entries
    assert np.array_equal(reopened.shape.parts[0].g.center, editor.shape.parts[0].g.center)
    assert len(editor.shape) == len(before) + 1

    registry = PluginRegistry()
    logits, attention = registry.create_backend("proxy").field(editor.shape)(np.zeros((4, 3)))
    assert logits.shape == (4,) and attention.shape == (4, len(editor.shape))
    try:
        registry.create_backend("eager", None)
    except MissingDependencyError as error:
        assert "pip install torch" in str(error), error
    else:
        raise AssertionError("the eager backend was built without torch")
    assert not any(m.split(".")[0] in {"torch", "trimesh", "skimage"} for m in sys.modules)
    print("ok")
    """
)


def test_the_core_edits_without_torch(tmp_path):
    result = subprocess.run(
        [sys.executable, "-c", _WITHOUT_HEAVY_PACKAGES, str(tmp_path / "s.session.npz")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0 and result.stdout.strip() == "ok", result.stdout + result.stderr
