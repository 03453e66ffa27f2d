"""Starting a real ``splice serve`` in a subprocess and reading the URL it prints."""

from __future__ import annotations

import re
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence

#: Runs ``splice serve`` through cmd_serve's own parser (the same function ``splice`` calls).
SERVE = (
    "import argparse, sys\n"
    "from splice_apps.cli import cmd_serve\n"
    "parser = argparse.ArgumentParser(prog='splice')\n"
    "cmd_serve.register(parser.add_subparsers())\n"
    "args = parser.parse_args(sys.argv[1:])\n"
    "sys.exit(args.func(args))\n"
)
URL = re.compile(r"http://127\.0\.0\.1:(\d+)/\?token=([\w-]+)")


def start_serve(
    arguments: Sequence[str], env: Mapping[str, str], wait_s: float = 60.0
) -> tuple[subprocess.Popen, int, str]:
    """``splice serve ARGUMENTS`` started; returns the process, its port and its token.

    The caller stops the process. Raises AssertionError (with the server's stderr) when no
    URL is printed within ``wait_s`` (the process is killed then).
    """
    command = [sys.executable, "-c", SERVE, "serve", *arguments]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=dict(env))
    match = None
    deadline = time.monotonic() + wait_s
    while match is None and time.monotonic() < deadline:
        line = process.stdout.readline()
        if not line:
            break
        match = URL.search(line)
    if match is None:
        stderr = process.stderr.read() if process.poll() is not None else ""
        if process.poll() is None:
            process.kill()
        process.communicate(timeout=10)
        raise AssertionError(f"no URL printed; stderr: {stderr}")
    return process, int(match.group(1)), match.group(2)
