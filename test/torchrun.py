"""Running ``python -m demos_ros.core.train`` under torchrun with 2 CPU processes (gloo) from a test."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def train_two_processes(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """``torchrun --standalone --nproc-per-node 2 -m demos_ros.core.train ARGS``, this checkout first."""
    env = {**os.environ, "PYTHONPATH": str(REPO), "OMP_NUM_THREADS": "1"}
    return subprocess.run([sys.executable, "-m", "torch.distributed.run", "--standalone", "--nnodes", "1",
                           "--nproc-per-node", "2", "-m", "demos_ros.core.train", *args],
                          capture_output=True, text=True, timeout=timeout, env=env, cwd=REPO)
