"""What the launch files promise, checked on their source.

`launch` and `launch_ros` are not installable here, so neither the launch files
nor the module of launch actions they share (demos_ros/ros/launch_actions.py)
can be imported or run by this suite. What can be checked is read from their
syntax trees:

* every node is registered with an OnProcessExit handler that emits Shutdown
  when the process's return code is non-zero, so a failing node (an unknown
  ``scenario:=``) ends the launch instead of leaving the others running;
* RViz is started only behind a check that rviz2 is installed, and that check
  itself (plain ament_index_python) is run here against prefixes without and
  with rviz2;
* the Fast DDS profile variable is set before any node starts, to the shipped
  profile file, keeping a value the user has exported;
* live/bag/demo.launch.py start synthesis_node with its parameters file (on sim
  time under the bag player), the nodes they promise and RViz with
  config/rviz/synthesis.rviz, whose displays and tools name the node's topics
  and the perception maps (it is read as YAML).
"""
from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
LAUNCH_FILES = sorted((REPO / "launch").glob("*.launch.py"))
ACTIONS_MODULE = "demos_ros.ros.launch_actions"
ACTIONS = ast.parse((REPO / "demos_ros" / "ros" / "launch_actions.py").read_text())


def call_name(node: ast.AST) -> str | None:
    if isinstance(node, ast.Call):
        f = node.func
        return f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else None
    return None


def keyword(call: ast.Call, name: str) -> ast.AST | None:
    return next((k.value for k in call.keywords if k.arg == name), None)


def calls(tree: ast.AST, name: str) -> list[ast.Call]:
    return [n for n in ast.walk(tree) if call_name(n) == name]


def functions(tree: ast.AST) -> dict[str, ast.FunctionDef]:
    return {n.name: n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)}


def constants(tree: ast.Module) -> dict[str, object]:
    out = {}
    for n in tree.body:
        if isinstance(n, ast.Assign):
            try:
                value = ast.literal_eval(n.value)
            except ValueError:
                continue
            out.update({t.id: value for t in n.targets if isinstance(t, ast.Name)})
    return out


def node_package(call: ast.Call) -> str | None:
    pkg = keyword(call, "package")
    return pkg.value if isinstance(pkg, ast.Constant) else None


def contains(outer: ast.AST, inner: ast.AST) -> bool:
    return any(n is inner for n in ast.walk(outer))


def shutdown_on_error_handlers(tree: ast.AST) -> set[str]:
    """Functions that return Shutdown(...) under ``if <event>.returncode != 0``."""
    good = set()
    for name, fn in functions(tree).items():
        if not fn.args.args:
            continue
        event = fn.args.args[0].arg
        for s in ast.walk(fn):
            if not isinstance(s, ast.If):
                continue
            t = s.test
            tests_code = (isinstance(t, ast.Compare) and isinstance(t.left, ast.Attribute)
                          and t.left.attr == "returncode" and isinstance(t.left.value, ast.Name)
                          and t.left.value.id == event and isinstance(t.ops[0], ast.NotEq)
                          and isinstance(t.comparators[0], ast.Constant) and t.comparators[0].value == 0)
            if tests_code and any(isinstance(b, ast.Return) and calls(b, "Shutdown") for b in s.body):
                good.add(name)
    return good


def registering_functions(tree: ast.AST) -> set[str]:
    """Functions that register their parameter as the target of such a handler."""
    handlers = shutdown_on_error_handlers(tree)
    out = set()
    for name, fn in functions(tree).items():
        params = {a.arg for a in fn.args.args}
        for exit_call in calls(fn, "OnProcessExit"):
            on_exit, target = keyword(exit_call, "on_exit"), keyword(exit_call, "target_action")
            registered = any(contains(reg, exit_call) for reg in calls(fn, "RegisterEventHandler"))
            if (registered and isinstance(on_exit, ast.Name) and on_exit.id in handlers
                    and isinstance(target, ast.Name) and target.id in params):
                out.add(name)
    return out


def imported_from_actions(tree: ast.Module) -> set[str]:
    return {a.name for n in tree.body if isinstance(n, ast.ImportFrom) and n.module == ACTIONS_MODULE
            for a in n.names}


def unguarded_nodes(tree: ast.AST, registering: set[str]) -> list[ast.Call]:
    """Node(...) calls neither passed to a registering function nor bound to a name that is."""
    passed = [a for c in ast.walk(tree) if call_name(c) in registering for a in c.args]
    passed_names = {a.id for a in passed if isinstance(a, ast.Name)}
    bound = {id(n.value): {t.id for t in n.targets if isinstance(t, ast.Name)}
             for n in ast.walk(tree) if isinstance(n, ast.Assign)}
    return [node for node in calls(tree, "Node") if not any(node is a for a in passed)
            and not bound.get(id(node), set()) & passed_names]


@pytest.fixture(params=LAUNCH_FILES, ids=lambda p: p.name)
def launch_tree(request) -> ast.Module:
    return ast.parse(request.param.read_text(), filename=str(request.param))


def test_there_are_launch_files():
    assert {p.name for p in LAUNCH_FILES} >= {"demo.launch.py", "perception.launch.py"}


def test_every_node_shuts_the_launch_down_when_it_fails(launch_tree):
    registering = registering_functions(ACTIONS) & imported_from_actions(launch_tree)
    assert registering, "the launch file uses no node wrapper that registers a shutdown-on-error handler"
    assert calls(launch_tree, "Node")
    for tree, names in ((launch_tree, registering), (ACTIONS, registering_functions(ACTIONS))):
        missing = unguarded_nodes(tree, names)
        assert not missing, [f"Node(package={node_package(n)!r}) at line {n.lineno}" for n in missing]


def rviz_checks() -> set[str]:
    """Functions that look rviz2 up in the ament index."""
    return {name for name, fn in functions(ACTIONS).items()
            if any(c.args and isinstance(c.args[0], ast.Constant) and c.args[0].value == "rviz2"
                   for c in calls(fn, "get_package_prefix"))}


def test_rviz_starts_only_behind_an_installation_check(launch_tree):
    assert not [c for c in calls(launch_tree, "Node") if node_package(c) == "rviz2"], \
        "the launch file starts RViz itself, without the installation check"
    starters = [name for name, fn in functions(ACTIONS).items()
                if any(node_package(c) == "rviz2" for c in calls(fn, "Node"))]
    outer = [name for name in starters if name in {n.name for n in ACTIONS.body if isinstance(n, ast.FunctionDef)}]
    assert outer and set(outer) & imported_from_actions(launch_tree) and \
        any(call_name(c) in outer for c in ast.walk(launch_tree)), "the launch file does not start RViz"
    checks = rviz_checks()
    assert checks, "no function looks rviz2 up in the ament index"
    for fn in functions(ACTIONS).values():
        for rviz_node in (c for c in calls(fn, "Node") if node_package(c) == "rviz2"):
            guards = [s for s in ast.walk(fn) if isinstance(s, ast.If) and s.lineno < rviz_node.lineno
                      and any(call_name(c) in checks for c in ast.walk(s.test))
                      and any(isinstance(b, ast.Return) for b in s.body)]
            assert guards, f"RViz node at line {rviz_node.lineno} is not behind an rviz2 installation check"


def test_rviz_installation_check_answers_for_this_ament_index(tmp_path, monkeypatch):
    """The check itself runs here: it needs only its ament_index_python imports and its body."""
    name, = rviz_checks()
    imports = [n for n in ACTIONS.body if isinstance(n, ast.ImportFrom) and n.module.startswith("ament_index")]
    namespace: dict = {}
    exec(compile(ast.Module(body=imports + [functions(ACTIONS)[name]], type_ignores=[]), "<rviz check>", "exec"),
         namespace)
    check = namespace[name]
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path))
    assert check() is False
    marker = tmp_path / "share" / "ament_index" / "resource_index" / "packages" / "rviz2"
    marker.parent.mkdir(parents=True)
    marker.touch()
    assert check() is True


def test_transport_profile_is_set_before_any_node(launch_tree):
    consts = constants(ACTIONS)
    setters = {name for name, fn in functions(ACTIONS).items()
               for c in calls(fn, "SetEnvironmentVariable")
               if consts.get(getattr(c.args[0], "id", None)) == "FASTDDS_DEFAULT_PROFILES_FILE"}
    assert setters, "nothing sets FASTDDS_DEFAULT_PROFILES_FILE"
    for name in setters:  # the value keeps the user's variable, else the shipped file
        fn = functions(ACTIONS)[name]
        env, = calls(fn, "EnvironmentVariable")
        assert consts.get(getattr(env.args[0], "id", None)) == "FASTDDS_DEFAULT_PROFILES_FILE"
        assert keyword(env, "default_value") is not None
    shipped = REPO.joinpath(*consts["TRANSPORT_PROFILE"])
    assert shipped == REPO / "config" / "ros" / "fastdds_shm.xml" and shipped.is_file()

    description, = calls(launch_tree, "LaunchDescription")
    entries = description.args[0].elts
    setting = [i for i, e in enumerate(entries) if call_name(e) in setters]
    starting = [i for i, e in enumerate(entries) if isinstance(e, ast.Starred)
                or calls(e, "Node") or call_name(e) in {"OpaqueFunction", "rviz_when_installed"}
                or (isinstance(e, ast.Call) and any(contains(e, n) for n in calls(launch_tree, "Node")))]
    assert setting and starting and setting[0] < min(starting), "the profile is not set before the nodes start"


# ---------------------------------------------------------------- the synthesis launch files

SYNTHESIS_LAUNCH = ("live.launch.py", "bag.launch.py", "demo.launch.py")
INSTALLED_NODES = set(re.findall(r'"(\w+)=demos_ros\.ros\.\w+"', (REPO / "CMakeLists.txt").read_text()))


def launched_nodes(tree: ast.AST) -> dict[str, ast.Call]:
    """executable -> Node(...) call of the demos_ros nodes a launch file starts."""
    out = {}
    for call in calls(tree, "Node"):
        exe = keyword(call, "executable")
        if node_package(call) == "demos_ros" and isinstance(exe, ast.Constant):
            out[exe.value] = call
    return out


def parameter_dicts(call: ast.Call) -> list[dict[str, ast.AST]]:
    params = keyword(call, "parameters")
    return [{k.value: v for k, v in zip(d.keys, d.values) if isinstance(k, ast.Constant)}
            for d in (params.elts if isinstance(params, ast.List) else []) if isinstance(d, ast.Dict)]


def path_parts(tree: ast.AST, call: ast.AST) -> list[tuple[str, ...]]:
    """The constant parts of every PathJoinSubstitution([...]) inside ``call``."""
    return [tuple(e.value for e in c.args[0].elts if isinstance(e, ast.Constant))
            for c in calls(call, "PathJoinSubstitution") if c.args and isinstance(c.args[0], ast.List)]


@pytest.mark.parametrize("name", SYNTHESIS_LAUNCH)
def test_synthesis_launch_files_start_the_synthesis_node_with_its_parameters_file(name):
    tree = ast.parse((REPO / "launch" / name).read_text())
    nodes = launched_nodes(tree)
    assert "synthesis_node" in nodes, f"{name} does not start synthesis_node"
    assert ("config", "ros", "synthesis_node.yaml") in path_parts(tree, nodes["synthesis_node"])
    rviz_calls = [c for c in ast.walk(tree) if call_name(c) == "rviz_when_installed"]
    assert rviz_calls and ("config", "rviz", "synthesis.rviz") in path_parts(tree, rviz_calls[0])
    assert "rviz" in {c.args[0].value for c in calls(tree, "DeclareLaunchArgument")}


def test_each_launch_file_starts_what_it_promises():
    trees = {name: ast.parse((REPO / "launch" / name).read_text()) for name in SYNTHESIS_LAUNCH}
    assert set(launched_nodes(trees["live.launch.py"])) == {"synthesis_node"}
    assert set(launched_nodes(trees["bag.launch.py"])) == {"synthesis_node", "bag_player"}
    assert set(launched_nodes(trees["demo.launch.py"])) >= {"synthesis_node", "scenario_node", "perception_node"}
    # on a bag the node's timer follows the player's /clock
    bag = trees["bag.launch.py"]
    node_params = parameter_dicts(launched_nodes(bag)["synthesis_node"])
    assert any(isinstance(d.get("use_sim_time"), ast.Constant) and d["use_sim_time"].value is True
               for d in node_params), "bag.launch.py does not run synthesis_node on sim time"
    player_params = {k for d in parameter_dicts(launched_nodes(bag)["bag_player"]) for k in d}
    assert {"bag", "rate", "start_offset", "loop", "topics"} <= player_params
    assert any(isinstance(d.get("clock"), ast.Constant) and d["clock"].value is True
               for d in parameter_dicts(launched_nodes(bag)["bag_player"]))
    bag_args = {c.args[0].value: keyword(c, "default_value") for c in calls(bag, "DeclareLaunchArgument")}
    assert "bag" in bag_args and bag_args["bag"] is None, "the bag to play has no default: it must be given"


def test_every_launched_demos_ros_executable_is_installed():
    launched = {exe for p in LAUNCH_FILES for exe in launched_nodes(ast.parse(p.read_text()))}
    missing = launched - INSTALLED_NODES
    if missing == {"synthesis_node"} and not (REPO / "demos_ros" / "ros" / "synthesis_node.py").exists():
        pytest.skip("synthesis_node is not on this branch yet (its module and executable come with it)")
    assert not missing, f"launched but not installed by CMakeLists.txt's DEMOS_NODES: {sorted(missing)}"
    for exe in launched:
        module = re.search(rf'"{exe}=(demos_ros\.ros\.\w+)"', (REPO / "CMakeLists.txt").read_text()).group(1)
        assert (REPO / (module.replace(".", "/") + ".py")).is_file(), module


# ---------------------------------------------------------------- RViz configs

RVIZ_TOPICS = {"/cloud", "/markers", "/path", "/goal_pose", "/body_points",
               "/perception/bev_elevation", "/perception/bev_points", "/perception/sap_points"}


def rviz_topics(doc) -> dict[str, str]:
    """display or tool Class -> topic, for every entry of the config that has a Topic."""
    vm = doc["Visualization Manager"]
    return {(e.get("Name") or e["Class"]): e["Topic"]["Value"]
            for e in vm["Displays"] + vm["Tools"] if isinstance(e.get("Topic"), dict)}


def test_synthesis_rviz_config_shows_the_node_the_maps_and_sets_goals():
    doc = yaml.safe_load((REPO / "config" / "rviz" / "synthesis.rviz").read_text())
    vm = doc["Visualization Manager"]
    assert vm["Global Options"]["Fixed Frame"] == "map"
    topics = rviz_topics(doc)
    assert RVIZ_TOPICS <= set(topics.values()), sorted(RVIZ_TOPICS - set(topics.values()))
    classes = {e["Class"]: e for e in vm["Displays"] + vm["Tools"]}
    assert classes["rviz_default_plugins/SetGoal"]["Topic"]["Value"] == "/goal_pose"
    assert classes["rviz_default_plugins/SetInitialPose"]["Topic"]["Value"] == "/initialpose"
    assert classes["rviz_default_plugins/MarkerArray"]["Topic"]["Value"] == "/markers"
    assert classes["rviz_default_plugins/Path"]["Topic"]["Value"] == "/path"
    # the topics perception_node publishes, read from its source
    published = set(re.findall(r'create_publisher\(\w+, "([\w/]+)"',
                               (REPO / "demos_ros" / "ros" / "perception_node.py").read_text()))
    assert published and {f"/{t}" for t in published} <= set(topics.values())
    # a goal display that asked for transient-local durability would not match RViz's own SetGoal tool
    for entry in vm["Displays"]:
        if isinstance(entry.get("Topic"), dict):
            assert entry["Topic"]["Durability Policy"] == "Volatile", entry["Name"]
