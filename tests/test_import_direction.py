"""The package layout of DESIGN.md section 1: epuck_sim <- policy_node <- irl_trainer.

Every import in the three packages (module level or inside a function, `import x`,
`from x import y`, importlib.import_module("x")) is parsed with ast; a package may import
itself and the packages below it, never one above. The feature extractor and the
reward-network format live in policy_node, ROS-free, and irl_trainer has no shim for them.
"""
import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RANK = {"epuck_sim": 0, "policy_node": 1, "irl_trainer": 2}


def imported_packages(source: str) -> set[str]:
    """Top-level names of the absolute imports in Python source (ours or not)."""
    out = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.add(node.module.split(".")[0])
        elif (isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", ""))
              in ("import_module", "__import__") and node.args
              and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)):
            out.add(node.args[0].value.split(".")[0])
    return out


def upward_imports(package: str, source: str) -> set[str]:
    return {p for p in imported_packages(source) if RANK.get(p, -1) > RANK[package]}


# The one upward import known today: swarm-sim-demo's optional --actor loads a trained actor
# with policy_node's loader, imported inside the function that needs it (so epuck_sim still
# imports and runs without policy_node). Listed here so it cannot spread or move to module
# level unnoticed; the test fails once it is gone, so the entry is removed with it.
KNOWN_LAZY_UPWARD = {"epuck_sim/epuck_sim/demo.py": ["policy_node"]}


def module_level_packages(source: str) -> set[str]:
    """Packages imported by statements outside any function (executed at import time)."""
    tree = ast.parse(source)
    lazy = {id(n) for f in ast.walk(tree) if isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef))
            for n in ast.walk(f)}
    top = ast.Module(body=[n for n in ast.walk(tree)
                           if isinstance(n, (ast.Import, ast.ImportFrom)) and id(n) not in lazy],
                     type_ignores=[])
    return imported_packages(ast.unparse(top)) if top.body else set()


def test_the_checker_sees_every_import_form():
    src = ("import irl_trainer.loop\nfrom policy_node import actor\n"
           "def f():\n    from irl_trainer.data import load_bag\n"
           "    importlib.import_module('irl_trainer.cli')\nfrom . import sibling\n")
    assert imported_packages(src) == {"irl_trainer", "policy_node"}
    assert upward_imports("epuck_sim", src) == {"irl_trainer", "policy_node"}
    assert upward_imports("policy_node", src) == {"irl_trainer"}
    assert upward_imports("irl_trainer", src) == set()
    assert module_level_packages(src) == {"irl_trainer", "policy_node"} and \
        module_level_packages("def f():\n    import irl_trainer\n") == set()


@pytest.mark.parametrize("package", sorted(RANK))
def test_nothing_imports_up(package):
    files = sorted((ROOT / package / package).rglob("*.py"))
    assert len(files) > 5, f"no sources found for {package}"
    bad = {str(f.relative_to(ROOT)): sorted(upward_imports(package, f.read_text()))
           for f in files}
    known = {f: p for f, p in KNOWN_LAZY_UPWARD.items() if f.startswith(package + "/")}
    assert {f: p for f, p in bad.items() if p} == known
    for f, packages in known.items():
        at_import = module_level_packages((ROOT / f).read_text())
        assert not at_import & set(packages), f"{f} imports {packages} at module level"


def test_features_and_reward_format_have_one_ros_free_home():
    assert not (ROOT / "irl_trainer" / "irl_trainer" / "features.py").exists()
    # ROS-free and simulator-free: of epuck_sim only the pure task modules (the registry the
    # features ask) and the constants they use are loaded, no physics, no ROS contract.
    code = ("import sys, policy_node.irl_features, policy_node.reward_model\n"
            "pure = ('epuck_sim', 'epuck_sim.constants', 'epuck_sim.kinematics', 'epuck_sim.files')\n"
            "print(sorted(m for m in sys.modules if m in ('rclpy', 'pymunk', 'irl_trainer') or\n"
            "             (m.startswith('epuck_sim') and m not in pure and not m.startswith('epuck_sim.tasks'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
    shims = [str(f.relative_to(ROOT)) for f in (ROOT / "irl_trainer" / "irl_trainer").rglob("*.py")
             if any(isinstance(n, ast.ImportFrom) and (n.module or "").startswith("policy_node.")
                    and any(a.name in ("*", "__all__") for a in n.names)
                    for n in ast.walk(ast.parse(f.read_text())))]
    assert shims == []           # the trainer imports policy_node's modules, re-exports none


def module_imports(package: str) -> dict[str, set[str]]:
    """{module: the modules of the same package it imports}, every import form and place
    (function-level imports count: hiding a circle inside a function does not break it)."""
    base_dir = ROOT / package
    files = sorted((base_dir / package).rglob("*.py"))

    def name_of(f: Path) -> str:
        parts = list(f.relative_to(base_dir).with_suffix("").parts)
        return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)

    modules = {name_of(f): f for f in files}
    graph: dict[str, set[str]] = {}
    for name, f in modules.items():
        here = name.split(".") if f.name == "__init__.py" else name.split(".")[:-1]
        targets: set[str] = set()
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.Import):
                targets.update(a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom):
                mod = (".".join(here[:len(here) - node.level + 1] + ([node.module] if node.module else []))
                       if node.level else node.module or "")
                targets.update([mod] + [f"{mod}.{a.name}" for a in node.names])
        # an import of a parent package (its __init__) is how Python reaches any module: not an edge
        graph[name] = {t for t in targets if t in modules and t != name and not name.startswith(t + ".")}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_cycle_finder_finds_a_circle_through_a_function_level_import():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


@pytest.mark.parametrize("package", sorted(RANK))
def test_no_import_circle_inside_a_package(package):
    graph = module_imports(package)
    assert len(graph) > 5 and any(graph.values()), f"no imports found in {package}"
    assert cycles(graph) == [], "modules that import each other (directly or around a circle)"
