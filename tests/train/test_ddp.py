"""Data-parallel training: two CPU processes under torchrun (gloo) stay in sync."""

import json
import os
import subprocess
import sys
from pathlib import Path

import torch
from safetensors.torch import load_file

WORKER = Path(__file__).with_name("ddp_worker.py")


def test_two_process_ddp_keeps_replicas_identical(tmp_path):
    # The worker imports the test helpers (tests.tiny_models), so the repository root goes on its path.
    root = str(Path(__file__).resolve().parents[2])
    env = {
        **os.environ,
        "OMP_NUM_THREADS": "1",
        "PYTHONPATH": os.pathsep.join(filter(None, [root, os.environ.get("PYTHONPATH")])),
    }
    command = [
        sys.executable, "-m", "torch.distributed.run",
        "--standalone", "--nproc_per_node", "2",
        str(WORKER), str(tmp_path),
    ]  # fmt: skip
    result = subprocess.run(command, capture_output=True, text=True, timeout=180, env=env)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    a = load_file(str(tmp_path / "rank0.safetensors"))
    b = load_file(str(tmp_path / "rank1.safetensors"))
    for key in a:
        torch.testing.assert_close(a[key], b[key], rtol=0, atol=0)
    rows = [json.loads((tmp_path / f"rank{r}.json").read_text()) for r in (0, 1)]
    assert rows[0]["steps"] == rows[1]["steps"] == 2 and rows[0]["pid"] != rows[1]["pid"]
    # The main process alone wrote the checkpoint and the metrics.
    assert (tmp_path / "checkpoint" / "weights.safetensors").is_file()
    assert (tmp_path / "metrics.jsonl").is_file()
