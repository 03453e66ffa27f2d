"""Atomic saves: old-or-new after a kill, no stale temporaries, modes kept, links written through."""

import contextlib
import os
import signal
import stat
import subprocess
import sys
import textwrap

from splice_core.atomic import NEW_FILE_MODE, write_atomic, write_text_atomic


def test_a_save_killed_midway_leaves_the_old_file_and_the_next_save_sweeps_its_temporary(tmp_path):
    target = tmp_path / "shape.npz"
    target.write_bytes(b"old")
    script = textwrap.dedent(
        f"""
        import time
        from splice_core.atomic import write_atomic

        def slow(file):
            file.write(b"new-but-unfinished")
            file.flush()
            print("writing", flush=True)
            time.sleep(60)

        write_atomic({str(target)!r}, slow)
        """
    )
    child = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "writing"
    os.kill(child.pid, signal.SIGKILL)
    child.wait(timeout=30)
    assert target.read_bytes() == b"old"
    assert len(list(tmp_path.glob(".shape.npz.*.tmp"))) == 1  # what the kill left behind
    write_atomic(target, lambda file: file.write(b"new"))
    assert target.read_bytes() == b"new"
    assert list(tmp_path.glob(".shape.npz.*.tmp")) == []


def test_modes_are_kept_and_new_files_are_readable(tmp_path):
    fresh = write_text_atomic(tmp_path / "fresh.txt", "a")
    assert stat.S_IMODE(fresh.stat().st_mode) == NEW_FILE_MODE
    private = tmp_path / "private.txt"
    private.write_text("x")
    private.chmod(0o600)
    write_text_atomic(private, "y")
    assert stat.S_IMODE(private.stat().st_mode) == 0o600 and private.read_text() == "y"


def test_a_symbolic_link_is_written_through(tmp_path):
    real = tmp_path / "data" / "real.txt"
    real.parent.mkdir()
    real.write_text("old")
    link = tmp_path / "link.txt"
    link.symlink_to(real)
    write_text_atomic(link, "new")
    assert link.is_symlink() and real.read_text() == "new"


def test_a_failing_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "t.txt"
    target.write_text("old")

    def fail(file):
        file.write(b"partial")
        raise RuntimeError("disk full")

    with contextlib.suppress(RuntimeError):
        write_atomic(target, fail)
    assert target.read_text() == "old" and list(tmp_path.glob(".t.txt.*")) == []
