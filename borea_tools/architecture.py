"""Structure figures of ``borea_sim`` for docs/architecture.md: ``python -m borea_tools.architecture``.

* speed-machinery lines: the code lines (not blank, not comment-only) of ``borea_sim/_compiled`` (or, before
  it existed, the same modules at the root) and of the flight log's forked writer,
* literal state offsets: subscripts by an integer literal (``x[6]``, ``out[3:6]``, ``s[-1]`` not counted:
  a negative index is the end, not a layout) and hand-numbered offset constants (a module-level
  ``UPPER_CASE = <int>`` or ``= OTHER + <int>``),
* functions with more than 12 parameters,
* file-level import cycles among ``borea_sim`` modules (grimp's import graph, lazy imports included;
  a cycle is a strongly connected component of more than one module).
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path
from typing import Any

import grimp

ROOT = Path(__file__).resolve().parent.parent
PKG = ROOT / "borea_sim"
#: the speed machinery before it was grouped (issue 18); after, every file of ``_compiled``
SPEED_BEFORE = ["_jit.py", "_jit_cache.py", "aot.py", "disk_cache.py", "pymath.py"]
FORKED_WRITER = "mission/log_stream.py"


def code_lines(path: Path) -> int:
    lines = (line.strip() for line in path.read_text().splitlines())
    return sum(1 for line in lines if line and not line.startswith("#"))


def _int_literal(node: ast.AST, least: int = 0) -> bool:
    return isinstance(node, ast.Constant) and type(node.value) is int and node.value >= least


def literal_offsets(tree: ast.Module, least: int = 0) -> tuple[int, int]:
    """Integer-literal subscripts (of value >= ``least``; a slice counts once) and hand-numbered
    module-level offset constants."""
    subscripts = 0
    for node in ast.walk(tree):
        if isinstance(node, ast.Subscript):
            s = node.slice
            parts = s.elts if isinstance(s, ast.Tuple) else [s]
            for p in parts:
                if isinstance(p, ast.Slice):
                    subscripts += any(_int_literal(b, max(least, 1)) for b in (p.lower, p.upper) if b)
                elif _int_literal(p, least):
                    subscripts += 1
    constants = 0
    for node in tree.body:
        if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name):
            name, v = node.targets[0].id, node.value
            if not (name.isupper() and "_" in name.strip("_")):
                continue
            if _int_literal(v) or (isinstance(v, ast.BinOp) and isinstance(v.op, ast.Add)
                                   and isinstance(v.left, ast.Name) and _int_literal(v.right)):
                constants += 1
    return subscripts, constants


def long_signatures(tree: ast.Module, limit: int = 12) -> list[tuple[str, int]]:
    out = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            a = node.args
            n = len(a.posonlyargs) + len(a.args) + len(a.kwonlyargs)
            n -= bool(a.args and a.args[0].arg in ("self", "cls"))
            if n > limit:
                out.append((node.name, n))
    return out


def cycles(graph: Any, prefix: str = "borea_sim") -> list[set[str]]:
    """The import cycles among the modules of ``prefix`` in a grimp graph: its strongly connected
    components of more than one module (Tarjan's algorithm, iterative)."""
    mods = sorted(m for m in graph.modules if m.startswith(prefix))
    edges = {m: sorted(graph.find_modules_directly_imported_by(m)) for m in mods}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on: set[str] = set()
    stack: list[str] = []
    out: list[set[str]] = []
    for root in mods:
        if root in index:
            continue
        work = [(root, 0)]
        while work:
            v, i = work.pop()
            if i == 0:
                index[v] = low[v] = len(index)
                stack.append(v)
                on.add(v)
            succ = [w for w in edges.get(v, []) if w in edges]
            if i < len(succ):
                work.append((v, i + 1))
                w = succ[i]
                if w not in index:
                    work.append((w, 0))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            if low[v] == index[v]:
                comp = set()
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.add(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    out.append(comp)
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[v])
    return out


def import_cycles(package: str = "borea_sim") -> list[set[str]]:
    """:func:`cycles` of ``package`` as found on ``sys.path`` (PYTHONPATH)."""
    return cycles(grimp.build_graph(package, cache_dir=None), package)


def main(argv: list[str] | None = None) -> int:
    """``python -m borea_tools.architecture [REPO]`` (default this checkout; put REPO first on PYTHONPATH
    for its import cycles)."""
    argv = sys.argv[1:] if argv is None else argv
    pkg = (Path(argv[0]).resolve() if argv else ROOT) / "borea_sim"
    compiled = sorted((pkg / "_compiled").glob("*.py"))
    speed = {p.relative_to(pkg).as_posix(): code_lines(p) for p in compiled} or \
        {n: code_lines(pkg / n) for n in SPEED_BEFORE if (pkg / n).exists()}
    subs = subs4 = consts = 0
    long: list[str] = []
    per_file: list[tuple[int, int, str]] = []
    for path in sorted(pkg.rglob("*.py")):
        tree = ast.parse(path.read_text())
        s, c = literal_offsets(tree)
        s4, _ = literal_offsets(tree, least=4)
        subs, subs4, consts = subs + s, subs4 + s4, consts + c
        if s4 + c:
            per_file.append((s4 + c, s, path.relative_to(pkg.parent).as_posix()))
        long += [f"{path.relative_to(pkg.parent)}:{name} ({n})" for name, n in long_signatures(tree)]
    cycles = import_cycles()
    parts = ", ".join(f"{k} {v}" for k, v in speed.items())
    print(f"speed-machinery code lines: {sum(speed.values())} ({parts}); forked log writer "
          f"{code_lines(pkg / FORKED_WRITER)}")
    print(f"integer-literal subscripts: {subs} (of an index >= 4, i.e. not an x/y/z or quaternion component: "
          f"{subs4}); hand-numbered offset constants: {consts}")
    for n4, n, f in sorted(per_file, reverse=True)[:25]:
        print(f"  {n4:4d} (all subscripts {n:4d}) {f}")
    print(f"functions > 12 parameters: {len(long)}")
    for item in long:
        print(f"  {item}")
    print(f"import cycles (SCCs > 1 module): {len(cycles)}, modules in them: {sum(map(len, cycles))}")
    for comp in cycles:
        print("  " + ", ".join(sorted(comp)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
