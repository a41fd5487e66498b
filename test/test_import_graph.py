"""The import graph of ``src/``: no circles, peer node packages, a pure model library.

The graph is read from the source with :mod:`ast` (every ``import`` and ``from ... import``,
at module level or inside a function), so a hidden function-local import counts as much
as one at the top. Package layers, from the bottom up:

* ``flexarm_model``: the ROS-free library; imports no ROS package and no flexarm package;
* ``flexarm_ros``: the shared ROS layer; imports only ``flexarm_model`` of flexarm;
* ``flexarm_planner``, ``flexarm_sim``, ``flexarm_control``: peer node packages; each
  imports ``flexarm_model`` and ``flexarm_ros``, never another node package;
* ``flexarm_bringup``: ``flexarm run``, the in-process loop, reports; may import all.
"""
import ast
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SRC = REPO / "src"
NODE_PACKAGES = ("flexarm_planner", "flexarm_sim", "flexarm_control")
#: Top-level modules of ROS 2 (rclpy and the message packages flexarm uses).
ROS_MODULES = ("rclpy", "rcl_interfaces", "builtin_interfaces", "std_msgs", "sensor_msgs",
               "geometry_msgs", "trajectory_msgs", "rosgraph_msgs", "diagnostic_msgs",
               "std_srvs", "visualization_msgs", "ament_index_python")
#: Which flexarm packages each package may import.
ALLOWED = {
    "flexarm_model": set(),
    "flexarm_ros": {"flexarm_model"},
    "flexarm_planner": {"flexarm_model", "flexarm_ros"},
    "flexarm_sim": {"flexarm_model", "flexarm_ros"},
    "flexarm_control": {"flexarm_model", "flexarm_ros"},
    "flexarm_bringup": {"flexarm_model", "flexarm_ros", *NODE_PACKAGES},
}


def _modules():
    """{dotted module name: path} of every Python module under src/<pkg>/<pkg>/."""
    out = {}
    for pkg_dir in sorted(SRC.iterdir()):
        root = pkg_dir / pkg_dir.name
        if not root.is_dir():
            continue
        for path in sorted(root.rglob("*.py")):
            rel = path.relative_to(pkg_dir).with_suffix("")
            parts = list(rel.parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


MODULES = _modules()


def _imports(name, path):
    """Dotted names a module imports (relative imports resolved)."""
    tree = ast.parse(path.read_text(), str(path))
    is_pkg = path.name == "__init__.py"
    base = name.split(".") if is_pkg else name.split(".")[:-1]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                stem = base[:len(base) - node.level + 1]
                mod = ".".join(stem + ([node.module] if node.module else []))
            else:
                mod = node.module
            subs = {f"{mod}.{a.name}" for a in node.names} & set(MODULES)
            found |= subs   # ``from pkg import module`` ties to the module ...
            if len(subs) < len(node.names):  # ... ``from pkg import name`` to the package
                found.add(mod)
    return found


GRAPH = {name: {m for m in _imports(name, path) if m in MODULES and m != name}
         for name, path in MODULES.items()}
ALL_IMPORTS = {name: _imports(name, path) for name, path in MODULES.items()}


def _package(module):
    return module.split(".")[0]


def test_the_graph_was_read():
    """A guard for the tests below: the walk finds the packages and their ties."""
    assert {_package(m) for m in MODULES} == set(ALLOWED)
    assert "flexarm_model.kinematics" in GRAPH["flexarm_model.dynamics"]
    assert "flexarm_ros.topics" in GRAPH["flexarm_sim.node"]


def test_no_import_circles():
    """No module reaches itself through imports (Tarjan's strongly connected components)."""
    index, low, on_stack, stack, circles = {}, {}, set(), [], []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(GRAPH[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                circles.append(sorted(comp))

    for v in sorted(GRAPH):
        if v not in index:
            visit(v)
    assert circles == [], f"import circles: {circles}"


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_package_layers(package):
    """Each package imports only the flexarm packages below it."""
    bad = sorted((m, imp) for m, imps in ALL_IMPORTS.items() if _package(m) == package
                 for imp in imps
                 if imp.startswith("flexarm_") and _package(imp) != package
                 and _package(imp) not in ALLOWED[package])
    assert bad == [], f"{package} imports what it may not: {bad}"


def test_node_packages_are_peers():
    for a in NODE_PACKAGES:
        for m, imps in ALL_IMPORTS.items():
            if _package(m) == a:
                others = sorted(i for i in imps if _package(i) in NODE_PACKAGES
                                and _package(i) != a)
                assert others == [], f"{m} imports another node package: {others}"


def test_model_library_imports_no_ros_and_loads_nothing_by_name():
    """flexarm_model imports no ROS module, and does not load a flexarm package by name
    (``importlib.import_module("flexarm_bringup...")`` would hide a dependency from the graph:
    subcommands of other packages register through entry points instead)."""
    ros = sorted((m, i) for m, imps in ALL_IMPORTS.items() if _package(m) == "flexarm_model"
                 for i in imps if i.split(".")[0] in ROS_MODULES)
    assert ros == [], f"flexarm_model imports ROS: {ros}"
    by_name = re.compile(r"""import_module\(\s*["']flexarm_""")
    hidden = [str(p.relative_to(REPO)) for m, p in MODULES.items()
              if _package(m) == "flexarm_model" and by_name.search(p.read_text())]
    assert hidden == []


def test_package_xml_declares_what_the_code_imports():
    """Every flexarm package a package imports is an exec_depend of its package.xml."""
    for package in ALLOWED:
        xml = (SRC / package / "package.xml").read_text()
        declared = set(re.findall(r"<exec_depend>(flexarm_\w+)</exec_depend>", xml))
        used = {_package(i) for m, imps in ALL_IMPORTS.items() if _package(m) == package
                for i in imps if i.startswith("flexarm_") and _package(i) != package}
        assert used <= declared, f"{package}/package.xml lacks {sorted(used - declared)}"
