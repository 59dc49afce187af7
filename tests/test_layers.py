"""The package's imports follow its declared layers (``[tool.soadwa] layers`` in pyproject.toml,
from the top down): no import cycle, no import that climbs to a layer above, no module over 600
lines. Every import counts, also one inside a function: it ties the two modules together just the
same. The code is read as text (ast); nothing of it is run. The checker is tried on small planted
packages too: a cycle, a climb and a 601-line module each make it fail, naming the file and line."""

from __future__ import annotations

import ast
import textwrap
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "soadwa_cli"
MAX_LINES = 600


def package_modules(root: Path) -> dict[str, Path]:
    """Dotted name (relative to the package, "" for its __init__) -> file, of every module."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def module_imports(name: str, path: Path, known: set[str], package: str) -> list[tuple[str, int]]:
    """(module of the package it imports, line) for every import statement of the file, wherever it
    stands; ``from a import b`` names module a.b when there is one, else a."""
    is_package = path.name == "__init__.py"

    def resolve(dotted: str) -> str | None:
        if dotted != package and not dotted.startswith(package + "."):
            return None
        rel = dotted[len(package) + 1:]
        while rel and rel not in known:
            rel = rel.rpartition(".")[0]
        return rel or None

    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found += [(resolve(alias.name), node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: from the module's own package, up level - 1
                base = [package, *name.split(".")] if name else [package]
                base = base if is_package else base[:-1]
                base = base[:len(base) - (node.level - 1)]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            for alias in node.names:
                target = resolve(f"{module}.{alias.name}") if alias.name != "*" else None
                found.append((target if target and target != name else resolve(module), node.lineno))
    return [(target, line) for target, line in found if target and target != name]


def layer_of(module: str, layers: list[list[str]]) -> int | None:
    """The index of the layer of `module`'s longest matching entry (None: in no layer)."""
    best = None
    for i, entries in enumerate(layers):
        for entry in entries:
            if (module == entry or module.startswith(entry + ".")) and (best is None or len(entry) > best[1]):
                best = (i, len(entry))
    return None if best is None else best[0]


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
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
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def layer_findings(root: Path, layers: list[list[str]], max_lines: int = MAX_LINES) -> list[str]:
    """Every cycle (with the imports that make it), climbing import, module in no layer and module
    over `max_lines` lines of the package at `root`, one line each, naming file and line."""
    package = root.name
    modules = package_modules(root)
    edges = {m: module_imports(m, p, set(modules), package) for m, p in modules.items()}

    def where(module: str, line: int) -> str:
        return f"{modules[module].relative_to(root.parent)}:{line}"

    # importing a package's module runs the package's __init__ first: that is no import of its own
    graph = {m: {t for t, _ in e if not (t == "" or modules[t].name == "__init__.py" and m.startswith(t + "."))}
             for m, e in edges.items()}
    findings = []
    for component in find_cycles(graph):
        links = sorted({f"{where(a, line)} imports {t}" for a in component for t, line in edges[a]
                        if t in component and t in graph[a]})
        findings.append(f"import cycle of {len(component)} modules: " + "; ".join(links))
    for m, e in sorted(edges.items()):
        if modules[m].name == "__init__.py" and not e:
            continue
        own = layer_of(m, layers)
        if own is None:
            findings.append(f"{modules[m].relative_to(root.parent)}: in no layer of [tool.soadwa] layers")
            continue
        for t, line in e:
            theirs = layer_of(t, layers)
            if theirs is not None and theirs < own:
                findings.append(f"{where(m, line)} imports {t}, a layer above ({layers[theirs]} over {layers[own]})")
    for m, p in sorted(modules.items()):
        n = len(p.read_text().splitlines())
        if n > max_lines:
            findings.append(f"{p.relative_to(root.parent)}: {n} lines, over {max_lines}")
    return findings


def declared_layers() -> list[list[str]]:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["soadwa"]["layers"]


def test_the_package_follows_its_layers():
    findings = layer_findings(PACKAGE, declared_layers())
    assert not findings, "\n".join(findings)


def test_every_declared_entry_is_a_module_or_package():
    modules = package_modules(PACKAGE)
    missing = [entry for layer in declared_layers() for entry in layer
               if entry not in modules and not any(m.startswith(entry + ".") for m in modules)]
    assert not missing, missing


# ----------------------------------------------------------------------------- the checker can fail

LAYERS = [["top"], ["low"]]


def _package(tmp_path: Path, files: dict[str, str]) -> Path:
    root = tmp_path / "pkg"
    for name, text in {"__init__.py": "", **files}.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(textwrap.dedent(text))
    return root


def test_a_clean_planted_package_has_no_finding(tmp_path):
    root = _package(tmp_path, {"top.py": "from pkg import low\n", "low.py": "import os\n"})
    assert layer_findings(root, LAYERS) == []


def test_a_planted_cycle_through_a_function_is_found_with_its_lines(tmp_path):
    root = _package(tmp_path, {"top.py": "from pkg.low import f\n",
                               "low.py": "def f():\n    from pkg import top\n    return top\n"})
    findings = layer_findings(root, [["top", "low"]])
    assert findings == ["import cycle of 2 modules: pkg/low.py:2 imports top; pkg/top.py:1 imports low"]


def test_a_planted_climb_is_found_with_its_line(tmp_path):
    root = _package(tmp_path, {"top.py": "x = 1\n", "low.py": "import os\n\n\ndef g():\n    from . import top\n"})
    assert layer_findings(root, LAYERS) == ["pkg/low.py:5 imports top, a layer above (['top'] over ['low'])"]


def test_a_planted_601_line_module_is_found(tmp_path):
    root = _package(tmp_path, {"top.py": "x = 1\n" * 601, "low.py": "y = 2\n" * 600})
    assert layer_findings(root, LAYERS) == ["pkg/top.py: 601 lines, over 600"]


def test_a_module_in_no_layer_is_found(tmp_path):
    root = _package(tmp_path, {"top.py": "", "low.py": "", "stray.py": ""})
    assert layer_findings(root, LAYERS) == ["pkg/stray.py: in no layer of [tool.soadwa] layers"]


@pytest.mark.parametrize("statement", ["from pkg.sub import low", "from . import low", "from .low import name",
                                       "import pkg.sub.low", "from pkg.sub.low import name"])
def test_every_form_of_import_is_read(tmp_path, statement):
    root = _package(tmp_path, {"top.py": "", "sub/__init__.py": "", "sub/low.py": "", "sub/other.py": statement + "\n"})
    assert layer_findings(root, [["sub.low"], ["top", "sub"]]) == [
        "pkg/sub/other.py:1 imports sub.low, a layer above (['sub.low'] over ['top', 'sub'])"]
