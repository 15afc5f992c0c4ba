"""The house in layers: import-linter's contracts hold, break on an upward import, and no module imports in a cycle."""

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
LINT = Path(sys.executable).with_name("lint-imports")
KERNELS = ("fpid/model/kernel.py", "fpid/model/simd.py")  # the two kernels may exceed the module size limit
MODULE_LINES = 400


def modules(root: Path = ROOT) -> dict[str, Path]:
    """Every module of fpid, analysis and the sweeper plugin by dotted name (a package by its __init__)."""
    found = {}
    for package in ("fpid", "analysis", "hydra_plugins/fpid_sweeper"):
        for path in sorted((root / package).rglob("*.py")):
            parts = path.relative_to(root).with_suffix("").parts
            found[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return found


def imports(path: Path, known: dict[str, Path]) -> set[str]:
    """The modules of `known` that a file imports anywhere in it (function-local imports included)."""
    targets = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            targets.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            for alias in node.names:
                submodule = f"{node.module}.{alias.name}"
                targets.add(submodule if submodule in known else node.module)
    return {target for target in targets if target in known}


def import_graph() -> dict[str, set[str]]:
    """Module -> the project modules it imports."""
    known = modules()
    return {name: imports(path, known) for name, path in known.items()}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module, and modules importing themselves (Tarjan)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(node):
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for target in graph[node]:
            if target not in index:
                visit(target)
                low[node] = min(low[node], low[target])
            elif target in on_stack:
                low[node] = min(low[node], index[target])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1 or node in graph[node]:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def test_no_module_imports_in_a_cycle_function_local_imports_included():
    assert cycles(import_graph()) == []


def test_the_cycle_finder_finds_a_cycle_through_a_function_local_import():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert cycles(graph) == [["a", "b", "c"]]


def test_fpid_modules_import_names_from_their_defining_module_not_through_a_lazy_package():
    """A package's __init__ loads its names lazily, which hides the real edge from both checks: name the module."""
    known = modules()
    defined = {name: defined_names(path) for name, path in known.items() if path.name == "__init__.py"}
    through = []
    for name, path in known.items():
        if not name.startswith("fpid.") or path.name == "__init__.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module in defined:
                through += [f"{name}: from {node.module} import {alias.name}" for alias in node.names
                            if f"{node.module}.{alias.name}" not in known and alias.name not in defined[node.module]]
    assert through == []


def defined_names(path: Path) -> set[str]:
    """Names a module defines at its top level (functions, classes, assignments)."""
    names = set()
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.Assign):
            names.update(target.id for target in node.targets if isinstance(target, ast.Name))
    return names


def test_no_module_is_over_400_lines_but_the_kernels():
    long = {str(path.relative_to(ROOT)): len(path.read_text().splitlines()) for path in modules().values()}
    assert {path: lines for path, lines in long.items() if lines > MODULE_LINES and path not in KERNELS} == {}


def test_every_layer_package_says_what_it_is_and_what_it_exports():
    for package in ("model", "settings", "problem", "store", "tuning", "export", "app"):
        source = (ROOT / "fpid" / package / "__init__.py").read_text()
        tree = ast.parse(source)
        docstring = ast.get_docstring(tree)
        assert docstring and "\n" not in docstring, package
        assert any(isinstance(node, ast.Assign) and node.targets[0].id == "__all__" for node in tree.body), package


def lint(root: Path) -> subprocess.CompletedProcess:
    """lint-imports on the tree at root (it puts the working directory first on the path)."""
    return subprocess.run([str(LINT)], cwd=root, capture_output=True, text=True, timeout=120)


def test_the_import_contracts_hold():
    result = lint(ROOT)
    assert result.returncode == 0, result.stdout[-3000:]
    assert "0 broken" in result.stdout


UPWARD = [  # (module file, a function-local import that runs the wrong way, the contract that must break)
    ("fpid/model/plant.py", "from fpid.settings.settings import Settings", "the model knows no settings"),
    ("fpid/model/metrics.py", "import pandas", "the model knows no settings, pandas"),
    ("fpid/names.py", "from fpid.model.kernel import closed_loop", "fpid in layers"),
    ("fpid/settings/values.py", "from fpid.problem.problem import Problem", "fpid in layers"),
    ("fpid/problem/fitness.py", "from fpid.tuning.pool import WorkerPool", "the problem knows no pool"),
    ("fpid/store/report.py", "from fpid.problem.fitness import rank", "fpid in layers"),
    ("fpid/store/files.py", "from fpid.tuning.loop import tune", "fpid in layers"),
    ("fpid/tuning/loop.py", "from fpid.app.job import run", "nothing imports the app"),
    ("analysis/common.py", "from fpid.app.main import entry", "nothing imports the app"),
]


@pytest.fixture(scope="module")
def tree(tmp_path_factory) -> Path:
    """A copy of the packages and pyproject.toml to break."""
    root = tmp_path_factory.mktemp("tree")
    for package in ("fpid", "analysis", "hydra_plugins"):
        shutil.copytree(ROOT / package, root / package, symlinks=True, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", root)
    return root


@pytest.mark.parametrize("module, line, contract", UPWARD)
def test_an_upward_import_breaks_a_contract(tree, module, line, contract):
    path = tree / module
    original = path.read_text()
    try:
        path.write_text(original + f"\n\ndef _upward():\n    {line}\n")
        result = lint(tree)
    finally:
        path.write_text(original)
    assert result.returncode != 0
    broken = [text for text in result.stdout.splitlines() if text.endswith("BROKEN")]
    assert any(text.startswith(contract) for text in broken), result.stdout[-2000:]


def test_ruff_finds_nothing():
    """Lint and import order as pyproject.toml configures them."""
    ruff = Path(sys.executable).with_name("ruff")
    result = subprocess.run([str(ruff), "check", "--quiet", str(ROOT)], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout[-3000:]
