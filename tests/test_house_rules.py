"""The house rules of issue 19 on the ground station, the mock and the stored-form model (the
planner's own are in tests/planner/test_shape.py): no module over 400 lines, no function over 60,
no import circle between the project's modules even counting the imports made inside functions
(so none of those breaks a circle), and every import inside a function says why it is deferred
(a comment on its line or just above it: a heavy library kept out of start-up)."""
import ast
import collections
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGES = ("gcs", "sitl_mock", "ap_mission")
ALL = PACKAGES + ("planner",)  # the planner's modules take part in circles through its facade


def _files(pkgs):
    return sorted(p for pkg in pkgs for p in (ROOT / pkg).rglob("*.py") if "__pycache__" not in p.parts)


def _module(p: pathlib.Path) -> str:
    parts = list(p.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module(p): p for p in _files(ALL)}


def _type_checking_only(tree) -> set[int]:
    """ids of the nodes under ``if TYPE_CHECKING:`` (never run, so never part of a circle)."""
    ids = set()
    for n in ast.walk(tree):
        if isinstance(n, ast.If) and "TYPE_CHECKING" in ast.unparse(n.test):
            ids |= {id(x) for x in ast.walk(n)}
    return ids


def _targets(node, mod: str, is_pkg: bool) -> set[str]:
    """The project's modules an import statement loads (a package's ``__init__`` included)."""
    if isinstance(node, ast.Import):
        names = [a.name for a in node.names]
    else:
        pkg = mod if is_pkg else mod.rpartition(".")[0]
        base = pkg.split(".")[: len(pkg.split(".")) - node.level + 1] if node.level else []
        target = ".".join(base + ([node.module] if node.module else []))
        names = [f"{target}.{a.name}" if f"{target}.{a.name}" in MODULES else target for a in node.names]
    out = set()
    for name in names:
        parts = name.split(".")
        out |= {q for k in range(1, len(parts) + 1) if (q := ".".join(parts[:k])) in MODULES}
    return out - {mod} - {q for q in out if mod.startswith(q + ".")}


def _graph() -> dict[str, set[str]]:
    g = collections.defaultdict(set)
    for mod, p in MODULES.items():
        tree = ast.parse(p.read_text())
        skip = _type_checking_only(tree)
        for n in ast.walk(tree):
            if isinstance(n, (ast.Import, ast.ImportFrom)) and id(n) not in skip:
                g[mod] |= _targets(n, mod, p.name == "__init__.py")
    return g


def _circles(g) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan, iterative)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]
    for root in sorted(MODULES):
        if root in index:
            continue
        work = [(root, iter(sorted(g.get(root, ()))))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(g.get(w, ())))))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    out.append(sorted(comp))
    return out


@pytest.mark.parametrize("path", [p.relative_to(ROOT).as_posix() for p in _files(PACKAGES)])
def test_no_module_over_400_lines_and_no_function_over_60(path):
    text = (ROOT / path).read_text()
    assert text.count("\n") <= 400, f"{path}: {text.count(chr(10))} lines"
    long = [f"{n.name} ({n.end_lineno - n.lineno + 1} lines)" for n in ast.walk(ast.parse(text))
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and n.end_lineno - n.lineno + 1 > 60]
    assert not long, f"{path}: {', '.join(long)}"


def test_no_import_circle_even_through_imports_inside_functions():
    assert _circles(_graph()) == []


def test_the_circle_finder_finds_one():
    assert _circles({"gcs": {"gcs.dialect"}, "gcs.dialect": {"gcs.link"}, "gcs.link": {"gcs"}}) == [
        ["gcs", "gcs.dialect", "gcs.link"]]


@pytest.mark.parametrize("path", [p.relative_to(ROOT).as_posix() for p in _files(PACKAGES)])
def test_every_import_inside_a_function_says_why(path):
    lines = (ROOT / path).read_text().splitlines()
    tree = ast.parse("\n".join(lines))
    silent = []
    for fn in ast.walk(tree):
        if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for n in ast.walk(fn):
                if isinstance(n, (ast.Import, ast.ImportFrom)):
                    near = lines[max(0, n.lineno - 4): n.end_lineno]
                    if not any("#" in ln for ln in near):
                        silent.append(f"line {n.lineno} in {fn.name}")
    assert not silent, f"{path}: imports inside functions without a comment saying why: {', '.join(silent)}"
