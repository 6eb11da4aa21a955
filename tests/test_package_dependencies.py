"""The package dependency graph of docs/architecture.md holds in the code.

docs/architecture.md, "Package dependencies", has two tables: which workspace package may
import which, and the layers. This test reads both from the page (so the page is the
source of truth and cannot drift) and checks, from the source files:

- every import of a workspace package by a package's modules is allowed by its row;
- each ament_python package.xml declares (exec_depend) exactly the workspace and ROS
  packages its modules import, and its test/ folder imports nothing beyond exec_depend +
  test_depend;
- every other third-party import is pinned in requirements.txt;
- the allowed graph has no cycle and every edge goes down the layers;
- no two modules import each other, directly or round a longer loop (imports inside
  functions count: a lazy import is still a dependency).
"""

from __future__ import annotations

import ast
import os
import pathlib
import re
import sys
import textwrap
import xml.etree.ElementTree as ET
from importlib import metadata

import pytest
from testing_helpers import ALL_PACKAGES, PYTHON_PACKAGES, REPO

ARCHITECTURE = REPO / "docs" / "architecture.md"
STDLIB = set(sys.stdlib_module_names) | {"__future__"}


# ---------------------------------------------------------------------------- reading


def markdown_table(text: str, header: tuple[str, ...]) -> list[list[str]]:
    """The body rows of the first markdown table whose header cells are ``header``."""
    lines = text.splitlines()
    for i, line in enumerate(lines):
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if tuple(cells) == header and i + 1 < len(lines) and set(lines[i + 1].replace("|", "").strip()) <= {"-", ":"}:
            rows = []
            for body in lines[i + 2:]:
                if not body.strip().startswith("|"):
                    break
                rows.append([c.strip() for c in body.strip().strip("|").split("|")])
            return rows
    raise AssertionError(f"docs/architecture.md has no table with header {header}")


def names_in(cell: str) -> set[str]:
    return set(re.findall(r"`([a-z_][a-z0-9_]*)`", cell))


def allowed_graph(text: str) -> dict[str, set[str]]:
    rows = markdown_table(text, ("package", "may import"))
    graph = {}
    for row in rows:
        (package,) = names_in(row[0])
        graph[package] = names_in(row[1]) if len(row) > 1 else set()
    return graph


def layers(text: str) -> dict[str, int]:
    out = {}
    for row in markdown_table(text, ("layer", "packages")):
        for package in names_in(row[1]):
            out[package] = int(row[0])
    return out


def imported_roots(tree: ast.AST) -> set[str]:
    """Top-level names of every absolute import in a module (anywhere in it)."""
    roots = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            roots |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            roots.add(node.module.split(".")[0])
        elif isinstance(node, ast.Call):
            func = node.func
            name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
            if name in ("import_module", "__import__") and node.args and isinstance(node.args[0], ast.Constant) \
                    and isinstance(node.args[0].value, str):
                roots.add(node.args[0].value.split(".")[0])
    return roots


def package_imports(package: str, folder: str) -> dict[str, set[pathlib.Path]]:
    """{imported top-level name: files importing it} over REPO/package/folder."""
    found: dict[str, set[pathlib.Path]] = {}
    root = REPO / package / folder
    for path in sorted(root.rglob("*.py")) if root.is_dir() else []:
        for name in imported_roots(ast.parse(path.read_text(), str(path))):
            found.setdefault(name, set()).add(path.relative_to(REPO))
    return found


def declared(package: str) -> tuple[set[str], set[str]]:
    """(exec_depend + depend, test_depend) of a package.xml."""
    root = ET.parse(REPO / package / "package.xml").getroot()
    run = {e.text.strip() for tag in ("exec_depend", "depend") for e in root.findall(tag)}
    test = {e.text.strip() for e in root.findall("test_depend")}
    return run, test


def ros_packages() -> set[str]:
    """Every ROS package installed: the ament index of AMENT_PREFIX_PATH (and .venv), plus the wheels' modules."""
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes.append(str(REPO / ".venv"))
    names = set()
    for prefix in prefixes:
        index = pathlib.Path(prefix, "share", "ament_index", "resource_index", "packages")
        if index.is_dir():
            names |= {p.name for p in index.iterdir()}
    # The ROS wheels on PyPI are distributions named ros-*; their import names are ROS packages.
    for module, dists in metadata.packages_distributions().items():
        if any(d.lower().startswith("ros-") for d in dists):
            names.add(module)
    return names


def pinned_distributions() -> set[str]:
    pins = set()
    for line in (REPO / "requirements.txt").read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        match = re.match(r"^([A-Za-z0-9_.\-]+)", line)
        if match and not line.startswith("-"):
            pins.add(re.sub(r"[-_.]+", "-", match.group(1)).lower())
    return pins


def local_test_helpers() -> set[str]:
    """Modules the tests import from the repository's helper folders (conftest puts them on sys.path)."""
    names = set()
    for folder in (REPO / "tests" / "support", REPO / "bringup_scripts" / "lib"):
        names |= {p.stem for p in folder.glob("*.py")}
    for package in PYTHON_PACKAGES:
        names |= {p.stem for p in (REPO / package / "test").glob("*.py")}
    return names


def module_graph(sources: dict[str, str]) -> dict[str, set[str]]:
    """{module: modules it imports} among ``sources`` ({dotted name: source}); packages end in .__init__ implicitly.

    ``from a.b import c`` counts as importing ``a.b.c`` when that is a module, else ``a.b``.
    A package's ``__init__`` importing its own submodules is not a dependency of those submodules.
    """
    graph: dict[str, set[str]] = {}
    packages = {name.rsplit(".", 1)[0] for name in sources if "." in name}
    for name, source in sources.items():
        is_package = name in packages
        deps = set()
        for node in ast.walk(ast.parse(source)):
            candidates = []
            if isinstance(node, ast.Import):
                candidates = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = name.split(".") if is_package else name.split(".")[:-1]
                    base = base[:len(base) - (node.level - 1)]
                    module = ".".join(base + ([node.module] if node.module else []))
                else:
                    module = node.module or ""
                candidates = [f"{module}.{alias.name}" for alias in node.names] + [module]
            for candidate in candidates:
                while candidate and candidate not in sources:
                    candidate = candidate.rpartition(".")[0]
                if candidate and candidate != name:
                    deps.add(candidate)
                    break
        graph[name] = deps
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one node (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    counter = 0

    def visit(v: str) -> None:
        nonlocal counter
        index[v] = low[v] = counter
        counter += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in graph:
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def workspace_sources() -> dict[str, str]:
    sources = {}
    for package in PYTHON_PACKAGES:
        base = REPO / package
        for path in sorted((base / package).rglob("*.py")):
            parts = list(path.relative_to(base).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            sources[".".join(parts)] = path.read_text()
    return sources


# ---------------------------------------------------------------------------- the checks

ARCH_TEXT = ARCHITECTURE.read_text()
GRAPH = allowed_graph(ARCH_TEXT)


def test_page_lists_every_package_once():
    assert set(GRAPH) == set(ALL_PACKAGES), "docs/architecture.md's dependency table and the workspace differ"
    assert set(layers(ARCH_TEXT)) == set(ALL_PACKAGES), "docs/architecture.md's layer table and the workspace differ"
    on_disk = {p.parent.name for p in REPO.glob("*/package.xml")}
    assert on_disk == set(ALL_PACKAGES), f"packages on disk {sorted(on_disk)} vs testing_helpers {sorted(ALL_PACKAGES)}"


def test_allowed_graph_goes_down_the_layers_and_has_no_cycle():
    level = layers(ARCH_TEXT)
    upward = [(a, b) for a, deps in GRAPH.items() for b in deps if level[b] >= level[a]]
    assert upward == [], f"edges that do not go down the layers: {upward}"
    assert cycles(GRAPH) == []


@pytest.mark.parametrize("package", PYTHON_PACKAGES)
def test_package_imports_only_what_its_row_allows(package):
    found = package_imports(package, package)
    used = {name for name in found if name in ALL_PACKAGES and name != package}
    bad = {name: sorted(map(str, found[name])) for name in used - GRAPH[package]}
    assert bad == {}, f"{package} imports packages docs/architecture.md does not allow it: {bad}"


@pytest.mark.parametrize("package", PYTHON_PACKAGES)
def test_package_xml_declares_exactly_what_the_modules_import(package):
    ros = ros_packages() | set(ALL_PACKAGES)
    run, _test = declared(package)
    found = package_imports(package, package)
    # A ROS package that is not installed (an optional import) counts when package.xml names it.
    imported = {name for name in found if (name in ros or name in run) and name != package}
    assert sorted(imported - run) == [], f"{package}/package.xml lacks exec_depend for {sorted(imported - run)}"
    assert sorted(run - imported) == [], f"{package}/package.xml declares packages its modules never import: " \
                                         f"{sorted(run - imported)}"


@pytest.mark.parametrize("package", PYTHON_PACKAGES)
def test_package_tests_import_only_declared_packages(package):
    ros = ros_packages() | set(ALL_PACKAGES)
    run, test = declared(package)
    found = package_imports(package, "test")
    imported = {name for name in found if name in ros and name != package}
    missing = imported - run - test
    assert sorted(missing) == [], f"{package}/test imports {sorted(missing)}, declared neither exec_depend " \
                                  f"nor test_depend in {package}/package.xml"


def test_third_party_imports_are_pinned():
    ros = ros_packages() | set(ALL_PACKAGES)
    helpers = local_test_helpers()
    pins = pinned_distributions()
    distributions = metadata.packages_distributions()
    unpinned = {}
    for package in PYTHON_PACKAGES:
        run, test = declared(package)
        for folder in (package, "test"):
            for name, files in package_imports(package, folder).items():
                if name in STDLIB or name in ros or name in run or name in test or name in helpers:
                    continue
                dists = {re.sub(r"[-_.]+", "-", d).lower() for d in distributions.get(name, [])}
                if not dists & pins:
                    unpinned[name] = sorted(map(str, files))[:3]
    assert unpinned == {}, f"imports of packages not pinned in requirements.txt: {unpinned}"


def test_no_module_import_cycle():
    sources = workspace_sources()
    assert len(sources) > 80, f"the source scan found only {len(sources)} modules"
    assert cycles(module_graph(sources)) == []


# ---------------------------------------------------------------------------- the checkers themselves


def test_cycle_finder_finds_direct_long_and_lazy_loops():
    sources = {
        "pkg": "",
        "pkg.a": "from pkg.b import x\n",
        "pkg.b": "def f():\n    from pkg import a\n",          # lazy, and through the package: still a -> b -> a
        "pkg.c": "import pkg.d\n",
        "pkg.d": "from . import e\n",
        "pkg.e": "from .c import y\n",                          # relative: c -> d -> e -> c
        "pkg.f": "import pkg.a\n",                              # into a loop, not part of one
    }
    assert cycles(module_graph(sources)) == [["pkg.a", "pkg.b"], ["pkg.c", "pkg.d", "pkg.e"]]
    fine = {"pkg": "from pkg.a import x\n", "pkg.a": "import numpy\n", "pkg.b": "from pkg.a import x\n"}
    assert cycles(module_graph(fine)) == []


def test_table_reader_and_import_scan():
    page = textwrap.dedent("""
        text
        | package | may import |
        |---|---|
        | `a` | |
        | `b` | `a` |
        | `c` | `a`, `b` |

        | layer | packages |
        |---|---|
        | 1 | `b`, `c` |
        | 0 | `a` |
    """)
    assert allowed_graph(page) == {"a": set(), "b": {"a"}, "c": {"a", "b"}}
    assert layers(page) == {"a": 0, "b": 1, "c": 1}
    assert cycles({"a": {"b"}, "b": {"a"}}) == [["a", "b"]]
    tree = ast.parse("import x.y\nfrom z import w\nfrom . import local\n"
                     "def f():\n    import importlib\n    importlib.import_module('q.r')\n")
    assert imported_roots(tree) == {"x", "z", "importlib", "q"}
