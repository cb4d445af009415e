"""A ROS user's `colcon build` of this repository works against the ROS install (here: the venv)."""
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_colcon_build_in_a_scratch_workspace(tmp_path):
    result = subprocess.run([str(REPO / "tools" / "colcon_check.sh"), str(tmp_path / "ws")],
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert "colcon build OK" in result.stdout
    log = (tmp_path / "ws" / "colcon_build.log").read_text()
    assert "Finished <<< demos_ros" in log
