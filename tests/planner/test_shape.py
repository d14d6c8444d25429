"""The planner's house rules (issue 19), checked on its source: no import circles between its
modules, no function-local import (but the one that defers pydantic), no module over 400 lines,
no function over 60; gcs imports only the planner's facade and data types; the oracle no planner."""
import ast
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
LOCAL_OK = {("planner/result.py", "from_dict"),  # deferred: pydantic costs ~0.2 s at import
            ("planner/terrain.py", "hgt_to_local_grid")}  # deferred: pymap3d (0.36 s), only .hgt tiles need it
FACADE = {"planner", "planner.result", "planner.scenario", "planner.validation", "planner.replan"}


def _files(pkg):
    return sorted(p for p in (ROOT / pkg).rglob("*.py") if "__pycache__" not in p.parts)


def _rel(p):
    return p.relative_to(ROOT).as_posix()


def _module(p):
    parts = list(p.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(p):
    """(module-level imported module names, function-local imports as (function, line))."""
    tree = ast.parse(p.read_text())
    mod = _module(p)
    pkg = mod if p.name == "__init__.py" else mod.rsplit(".", 1)[0]
    top, local = set(), []
    for fn in ast.walk(tree):
        if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            local += [(fn.name, n.lineno) for n in ast.walk(fn) if isinstance(n, (ast.Import, ast.ImportFrom))]
    for n in tree.body:
        if isinstance(n, ast.Import):
            top |= {a.name for a in n.names}
        elif isinstance(n, ast.ImportFrom):
            base = pkg.split(".")[: len(pkg.split(".")) - n.level + 1] if n.level else []
            target = ".".join(base + ([n.module] if n.module else []))
            top |= {f"{target}.{a.name}" for a in n.names} | ({target} if n.module else set())
    return top, local


@pytest.mark.parametrize("path", [_rel(p) for p in _files("planner")] + [_rel(p) for p in _files("bench/oracle")])
def test_no_module_over_400_lines_and_no_function_over_60(path):
    text = (ROOT / path).read_text()
    assert text.count("\n") <= 400, f"{path}: {text.count(chr(10))} lines"
    long = [(n.name, n.end_lineno - n.lineno + 1) for n in ast.walk(ast.parse(text))
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and n.end_lineno - n.lineno + 1 > 60]
    assert not long, f"{path}: {long}"


def test_no_import_circles_and_no_local_imports_in_the_planner():
    mods = {_module(p): p for p in _files("planner")}
    graph, local = {}, []
    for m, p in mods.items():
        top, loc = _imports(p)
        graph[m] = {t for t in top if t in mods and t != m}
        local += [(_rel(p), fn, line) for fn, line in loc if (_rel(p), fn) not in LOCAL_OK]
    assert not local, local
    state = {}

    def visit(m, stack):  # depth-first: a module met again on the current path closes a circle
        state[m] = "open"
        for t in sorted(graph[m]):
            if state.get(t) == "open":
                raise AssertionError("import circle: " + " -> ".join(stack[stack.index(t):] + [t]))
            if t not in state:
                visit(t, stack + [t])
        state[m] = "done"

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])


def test_gcs_imports_only_the_planners_facade_and_data_types():
    bad = []
    for p in _files("gcs"):
        for n in ast.walk(ast.parse(p.read_text())):
            names = [a.name for a in n.names] if isinstance(n, ast.Import) else \
                [n.module] if isinstance(n, ast.ImportFrom) and n.module and not n.level else []
            bad += [(_rel(p), x) for x in names if x.split(".")[0] == "planner" and x not in FACADE]
    assert not bad, bad


def test_the_oracle_imports_no_planner_code():
    for p in _files("bench/oracle"):
        for n in ast.walk(ast.parse(p.read_text())):
            names = [a.name for a in n.names] if isinstance(n, ast.Import) else \
                [n.module or ""] if isinstance(n, ast.ImportFrom) else []
            assert not any(x.split(".")[0] == "planner" for x in names), (_rel(p), names)
