"""package.xml is a valid format-3 manifest naming every ROS package the code imports or the
launch files start; setup.py builds the ROS-free core distribution."""
import ast
import re
import subprocess
import sys
import zipfile
from pathlib import Path

from catkin_pkg.package import parse_package

REPO = Path(__file__).resolve().parents[1]
ROS_IMPORT = re.compile(r"^\s*(?:from|import)\s+([a-z0-9_]+)", re.M)
ROS_PACKAGES_PREFIXES = ("rclpy", "ament_index_python", "launch", "launch_ros")


def imported_ros_packages() -> set[str]:
    names = set()
    for path in list((REPO / "demos_ros").rglob("*.py")) + list((REPO / "launch").glob("*.py")):
        for name in ROS_IMPORT.findall(path.read_text()):
            if name.endswith(("_msgs", "_srvs", "_interfaces")) or name in ROS_PACKAGES_PREFIXES:
                names.add(name)
    return names


def test_manifest_is_valid_format_3_with_real_dependencies():
    pkg = parse_package(str(REPO / "package.xml"))
    pkg.validate()
    assert pkg.package_format == 3 and pkg.name == "demos_ros"
    assert pkg.get_build_type() == "ament_cmake"
    declared = {d.name for d in pkg.build_depends + pkg.exec_depends + pkg.buildtool_depends}
    missing = imported_ros_packages() - declared
    assert not missing, f"imported but not declared in package.xml: {sorted(missing)}"
    assert "rosidl_interface_packages" in {g.name for g in pkg.member_of_groups}


def launched_packages() -> set[str]:
    """The ``package=`` of every launch_ros ``Node(...)`` in launch/ and the launch actions it uses."""
    names = set()
    for path in list((REPO / "launch").glob("*.py")) + list((REPO / "demos_ros").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "Node":
                names.update(k.value.value for k in node.keywords
                             if k.arg == "package" and isinstance(k.value, ast.Constant))
    return names


def test_manifest_declares_every_package_the_launch_files_start():
    pkg = parse_package(str(REPO / "package.xml"))
    launched = launched_packages()
    assert "rviz2" in launched and "demos_ros" in launched
    missing = launched - {pkg.name} - {d.name for d in pkg.exec_depends}
    assert not missing, f"started by a launch file but not an exec_depend in package.xml: {sorted(missing)}"


def test_setup_py_builds_the_core_wheel(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(tmp_path), str(REPO)],
        capture_output=True, text=True, timeout=300, cwd=tmp_path,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    wheel, = tmp_path.glob("demos_ros_core-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "demos_ros/core/config.py" in names and "demos_ros/core/record.py" in names
    assert not any(n.startswith("demos_ros/msg/") for n in names)  # messages need the ROS build
    assert any(n.endswith("data/share/demos_ros/config/perception.yaml") for n in names)
    requires = [n for n in names if n.endswith("METADATA")]
    meta = zipfile.ZipFile(wheel).read(requires[0]).decode()
    requires_dist = [line for line in meta.splitlines() if line.startswith("Requires-Dist:")]
    assert "Requires-Dist: torch==2.15.0" in requires_dist
    assert not any("ros-" in line or "rclpy" in line for line in requires_dist)
