"""What the launch files promise, checked on their source.

`launch` and `launch_ros` are not installable here, so the launch files cannot
be imported or run by this suite (they have been run under a real `ros2
launch` elsewhere). What can be checked is read from their syntax tree:

* every node is registered with an OnProcessExit handler that emits Shutdown
  when the process's return code is non-zero, so a failing node (an unknown
  ``scenario:=``) ends the launch instead of leaving the others running;
* RViz is started only behind a check that rviz2 is installed, and that check
  itself (plain ament_index_python) is run here against a prefix without and
  with rviz2;
* the Fast DDS profile variable is set before any node starts, to the shipped
  profile file.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
LAUNCH_FILES = sorted((REPO / "launch").glob("*.launch.py"))
PROFILE_VAR = "FASTDDS_DEFAULT_PROFILES_FILE"


def call_name(node: ast.AST) -> str | None:
    if isinstance(node, ast.Call):
        f = node.func
        return f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else None
    return None


def keyword(call: ast.Call, name: str) -> ast.AST | None:
    return next((k.value for k in call.keywords if k.arg == name), None)


def calls(tree: ast.AST, name: str) -> list[ast.Call]:
    return [n for n in ast.walk(tree) if call_name(n) == name]


def functions(tree: ast.Module) -> dict[str, ast.FunctionDef]:
    return {n.name: n for n in tree.body if isinstance(n, ast.FunctionDef)}


def constants(tree: ast.Module) -> dict[str, object]:
    out = {}
    for n in tree.body:
        if isinstance(n, ast.Assign) and isinstance(n.value, ast.Constant):
            out.update({t.id: n.value.value for t in n.targets if isinstance(t, ast.Name)})
    return out


def node_package(call: ast.Call) -> str | None:
    pkg = keyword(call, "package")
    return pkg.value if isinstance(pkg, ast.Constant) else None


def shutdown_on_error_handlers(tree: ast.Module) -> set[str]:
    """Functions that return Shutdown(...) only under a test of ``<event>.returncode`` against 0."""
    good = set()
    for name, fn in functions(tree).items():
        if not fn.args.args:
            continue
        event = fn.args.args[0].arg
        for test_node in ast.walk(fn):
            if not isinstance(test_node, ast.If):
                continue
            t = test_node.test
            checks_code = (isinstance(t, ast.Compare) and isinstance(t.left, ast.Attribute)
                           and t.left.attr == "returncode" and isinstance(t.left.value, ast.Name)
                           and t.left.value.id == event and isinstance(t.ops[0], ast.NotEq)
                           and isinstance(t.comparators[0], ast.Constant) and t.comparators[0].value == 0)
            shuts_down = any(isinstance(s, ast.Return) and calls(s, "Shutdown") for s in test_node.body)
            if checks_code and shuts_down:
                good.add(name)
    return good


def guarded_node_names(tree: ast.Module) -> tuple[set[str], set[int]]:
    """Names of functions that register a node argument with such a handler, and the ids of
    Node expressions registered directly."""
    handlers = shutdown_on_error_handlers(tree)
    registering, direct = set(), set()
    for reg in calls(tree, "RegisterEventHandler"):
        for exit_call in calls(reg, "OnProcessExit"):
            on_exit, target = keyword(exit_call, "on_exit"), keyword(exit_call, "target_action")
            if not (isinstance(on_exit, ast.Name) and on_exit.id in handlers):
                continue
            if isinstance(target, ast.Name):
                direct.add(target.id)
    for name, fn in functions(tree).items():
        params = {a.arg for a in fn.args.args}
        if params & direct:
            registering.add(name)
    return registering, direct


@pytest.fixture(params=LAUNCH_FILES, ids=lambda p: p.name)
def launch_tree(request) -> ast.Module:
    return ast.parse(request.param.read_text(), filename=str(request.param))


def test_there_are_launch_files():
    assert {p.name for p in LAUNCH_FILES} >= {"demo.launch.py", "perception.launch.py"}


def test_every_node_shuts_the_launch_down_when_it_fails(launch_tree):
    assert shutdown_on_error_handlers(launch_tree), "no OnProcessExit handler that emits Shutdown on returncode != 0"
    registering, direct_names = guarded_node_names(launch_tree)
    # Node(...) expressions: each must be passed to a registering function, or bound to a name
    # that is a handler's target_action, or bound to a name passed to a registering function.
    bound = {}
    for n in ast.walk(launch_tree):
        if isinstance(n, ast.Assign) and call_name(n.value) == "Node":
            bound[id(n.value)] = {t.id for t in n.targets if isinstance(t, ast.Name)}
    passed_to_registering = set()
    for c in ast.walk(launch_tree):
        if call_name(c) in registering:
            for a in c.args:
                passed_to_registering.add(id(a))
                if isinstance(a, ast.Name):
                    passed_to_registering.add(a.id)
    nodes = calls(launch_tree, "Node")
    assert nodes
    for node in nodes:
        names = bound.get(id(node), set())
        guarded = (id(node) in passed_to_registering or names & direct_names
                   or names & {x for x in passed_to_registering if isinstance(x, str)})
        assert guarded, f"Node(package={node_package(node)!r}) at line {node.lineno} has no shutdown-on-error handler"


def test_rviz_starts_only_behind_an_installation_check(launch_tree):
    rviz_nodes = [c for c in calls(launch_tree, "Node") if node_package(c) == "rviz2"]
    assert rviz_nodes, "the launch file starts no RViz"
    checks = {name for name, fn in functions(launch_tree).items()
              if any(call_name(c) == "get_package_prefix" and isinstance(c.args[0], ast.Constant)
                     and c.args[0].value == "rviz2" for c in calls(fn, "get_package_prefix"))}
    assert checks, "no function looks rviz2 up in the ament index"
    for fn in functions(launch_tree).values():
        inside = [c for c in rviz_nodes if any(c is n for n in ast.walk(fn))]
        for rviz_node in inside:
            guards = [s for s in ast.walk(fn) if isinstance(s, ast.If) and s.lineno < rviz_node.lineno
                      and any(call_name(c) in checks for c in ast.walk(s.test))
                      and any(isinstance(b, ast.Return) for b in s.body)]
            assert guards, f"RViz node at line {rviz_node.lineno} is not behind an rviz2 installation check"
    top_level_rviz = [c for c in rviz_nodes
                      if not any(any(c is n for n in ast.walk(fn)) for fn in functions(launch_tree).values())]
    assert not top_level_rviz, "an RViz node outside any function cannot be behind a check"


def test_rviz_installation_check_answers_for_this_ament_index(launch_tree, tmp_path, monkeypatch):
    """The check itself runs here: only its ament_index_python imports and its own body are needed."""
    fns = functions(launch_tree)
    name = next(n for n, fn in fns.items() if calls(fn, "get_package_prefix"))
    imports = [n for n in launch_tree.body if isinstance(n, ast.ImportFrom) and n.module.startswith("ament_index")]
    namespace: dict = {}
    exec(compile(ast.Module(body=imports + [fns[name]], type_ignores=[]), "<launch check>", "exec"), namespace)
    check = namespace[name]
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path))
    assert check() is False
    marker = tmp_path / "share" / "ament_index" / "resource_index" / "packages" / "rviz2"
    marker.parent.mkdir(parents=True)
    marker.touch()
    assert check() is True


def test_transport_profile_is_set_before_any_node(launch_tree):
    consts = constants(launch_tree)
    description = calls(launch_tree, "LaunchDescription")
    assert len(description) == 1 and isinstance(description[0].args[0], ast.List)
    entries = description[0].args[0].elts

    def is_profile_setting(e: ast.AST) -> bool:
        if call_name(e) != "SetEnvironmentVariable":
            return False
        var = e.args[0]
        value = var.value if isinstance(var, ast.Constant) else consts.get(var.id) if isinstance(var, ast.Name) else None
        return value == PROFILE_VAR

    starts_process = [i for i, e in enumerate(entries)
                      if isinstance(e, ast.Starred) or call_name(e) in ("Node", "OpaqueFunction")]
    setting = [i for i, e in enumerate(entries) if is_profile_setting(e)]
    assert setting and starts_process and setting[0] < min(starts_process)
    # the value defaults to the shipped file (and keeps one the user has exported)
    paths = [c for c in calls(entries[setting[0]], "PathJoinSubstitution")] + \
        [c for c in calls(launch_tree, "PathJoinSubstitution")]
    shipped = [c for c in paths if any(isinstance(a, ast.Constant) and a.value == "fastdds_shm.xml"
                                       for a in ast.walk(c))]
    assert shipped, "the profile path is not the shipped fastdds_shm.xml"
    parts = [a.value for a in shipped[0].args[0].elts[1:]]
    assert (REPO.joinpath(*parts)).is_file(), parts
    assert calls(entries[setting[0]], "EnvironmentVariable"), "a profile the user exported would be overwritten"
