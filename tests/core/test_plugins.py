"""Plugin loading, including a real third-party package found through its entry point."""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from splice_core import Editor, PluginError, PluginRegistry, hookimpl
from splice_core.plugins import DISABLE_AUTOLOAD_ENV
from splice_ops import MoveOp
from tests.strategies import small_chair

BUILTIN_OPS = {"move", "rotate", "scale", "copy", "delete", "mix", "interpolate", "refine", "vary"}

PLUGIN_SOURCE = textwrap.dedent(
    '''
    """A third-party SPLICE plugin: an op that lifts parts."""
    import attrs
    from splice_core import Operation, hookimpl, select_parts
    from splice_core.op import finite_float, parts_field


    @attrs.frozen
    class LiftOp(Operation):
        name = "lift"
        summary = "raise parts by a height"
        parts: tuple = parts_field()
        height: float = attrs.field(default=0.1, converter=finite_float("height"), metadata={"help": "how far up"})

        def apply(self, shape, ctx):
            idx = select_parts(shape, self.parts)
            return shape.replace_parts({i: shape.parts[i].with_pose(shape.parts[i].g.translated((0, self.height, 0)))
                                        for i in idx})


    @hookimpl
    def splice_register_ops():
        return [LiftOp]
    '''
)


@pytest.fixture
def plugin_site(tmp_path):
    """A directory holding an installed distribution 'splice-lift' with its dist-info."""
    site = tmp_path / "site"
    site.mkdir()
    (site / "splice_lift.py").write_text(PLUGIN_SOURCE)
    info = site / "splice_lift-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: splice-lift\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[splice.plugins]\nlift = splice_lift\n")
    (info / "RECORD").write_text("")
    return site


def test_builtins_load_without_autoload():
    registry = PluginRegistry(autoload=False)
    assert set(registry.ops) == BUILTIN_OPS
    assert registry.op_owners["move"] == "splice_ops"


def test_third_party_op_through_entry_point_in_python(plugin_site, monkeypatch):
    monkeypatch.syspath_prepend(str(plugin_site))
    monkeypatch.delenv(DISABLE_AUTOLOAD_ENV, raising=False)
    registry = PluginRegistry()
    assert set(registry.ops) == BUILTIN_OPS | {"lift"} and registry.op_owners["lift"] == "lift"
    editor = Editor(small_chair(), registry=registry)
    editor.apply("lift", parts="leg", height=0.25)
    assert editor.shape[2].g.center[1] == pytest.approx(small_chair()[2].g.center[1] + 0.25)
    monkeypatch.setenv(DISABLE_AUTOLOAD_ENV, "1")
    assert "lift" not in PluginRegistry().ops


def run_cli(args, site, cwd, disable=False):
    env = {k: v for k, v in os.environ.items() if k != DISABLE_AUTOLOAD_ENV}
    env["PYTHONPATH"] = str(site)
    if disable:
        env[DISABLE_AUTOLOAD_ENV] = "1"
    splice = Path(sys.executable).with_name("splice")
    command = [str(splice)] if splice.exists() else [sys.executable, "-m", "splice_apps.cli.main"]
    return subprocess.run(command + args, env=env, cwd=cwd, capture_output=True, text=True, timeout=120)


def test_third_party_op_through_entry_point_from_cli(plugin_site, tmp_path):
    listed = run_cli(["ops", "--json"], plugin_site, tmp_path)
    assert listed.returncode == 0, listed.stderr
    ops = {row["name"]: row for row in json.loads(listed.stdout)}
    assert set(ops) == BUILTIN_OPS | {"lift"}
    assert [p["name"] for p in ops["lift"]["params"]] == ["parts", "height"]
    assert run_cli(["new", "s.npz"], plugin_site, tmp_path).returncode == 0
    edit = run_cli(["edit", "s.npz", "lift", "-p", "parts=leg", "-p", "height=0.5"], plugin_site, tmp_path)
    assert edit.returncode == 0, edit.stderr
    shown = json.loads(run_cli(["show", "s.npz", "--json"], plugin_site, tmp_path).stdout)
    legs = [p for p in shown["parts"] if p["label"] == "leg"]
    assert all(p["center"][1] > 0.2 for p in legs)
    without = run_cli(["ops", "--json"], plugin_site, tmp_path, disable=True)
    assert {row["name"] for row in json.loads(without.stdout)} == BUILTIN_OPS


def test_duplicate_op_names_are_rejected():
    class Clash:
        @hookimpl
        def splice_register_ops(self):
            return [MoveOp]

    with pytest.raises(PluginError, match="duplicate op name 'move'"):
        PluginRegistry(plugins=[Clash()], autoload=False)


def test_unknown_hook_implementation_is_rejected():
    class Typo:
        @hookimpl
        def splice_register_opps(self):
            return []

    with pytest.raises(PluginError, match="unknown hook"):
        PluginRegistry(plugins=[Typo()], autoload=False)


def test_hook_with_wrong_arguments_is_rejected():
    class WrongArgs:
        @hookimpl
        def splice_validate_op(self, operation, shape):
            pass

    with pytest.raises(PluginError, match="cannot register plugin"):
        PluginRegistry(plugins=[WrongArgs()], autoload=False)


def test_non_op_registration_is_rejected():
    class NotAnOp:
        @hookimpl
        def splice_register_ops(self):
            return [dict]

    with pytest.raises(PluginError, match="not a named Operation class"):
        PluginRegistry(plugins=[NotAnOp()], autoload=False)


def test_broken_entry_point_is_reported(tmp_path, monkeypatch):
    site = tmp_path / "broken"
    info = site / "splice_broken-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: splice-broken\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[splice.plugins]\nbroken = splice_broken_missing_module\n")
    monkeypatch.syspath_prepend(str(site))
    with pytest.raises(PluginError, match="plugin 'broken'.*failed to import"):
        PluginRegistry(autoload=True)
