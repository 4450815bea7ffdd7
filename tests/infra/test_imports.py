"""The package's import structure: stages import only stages to their left, and nothing imports in a circle.

Every ``import`` and ``from ... import`` statement of every module is read, at module level and inside
functions alike (an import hidden in a function still makes the stages depend on each other).
"""

from __future__ import annotations

import ast
from pathlib import Path

import gentlegrasp_min

PACKAGE = Path(gentlegrasp_min.__file__).parent
NAME = "gentlegrasp_min"

#: The pipeline's order (docs/architecture.md): a module may import its own stage and those before it.
#: The shared utilities come first; ``control`` is the design's name for the controllers stage.
ORDER = {
    "": 0, "_checks": 0, "_equality": 0, "io": 0, "plotstyle": 0, "blas": 0, "results": 0,
    "markers": 1, "fem": 2, "contact": 3, "objects": 4, "controllers": 5, "control": 5, "sim": 6,
    "demos": 7, "model": 8, "evaluate": 9, "study": 10, "course": 11, "cli": 12, "__main__": 13,
}


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def imports_of(name: str, path: Path, known: set[str]) -> set[tuple[str, int]]:
    """The package modules ``name`` imports, each with the line of its first import statement."""
    is_package = path.name == "__init__.py"
    found: dict[str, int] = {}
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        targets = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_package else name.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            targets = [f"{module}.{a.name}" if f"{module}.{a.name}" in known else module for a in node.names]
        for t in targets:
            if t != NAME and not t.startswith(NAME + "."):
                continue
            while t not in known and "." in t:
                t = t.rsplit(".", 1)[0]
            if t != name:
                found.setdefault(t, node.lineno)
    return set(found.items())


def graph() -> dict[str, dict[str, int]]:
    mods = modules()
    known = set(mods)
    return {m: dict(imports_of(m, p, known)) for m, p in mods.items()}


def stage(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def test_every_module_belongs_to_a_stage():
    unknown = sorted(m for m in modules() if stage(m) not in ORDER)
    assert not unknown, f"modules outside every stage of ORDER: {unknown}"


def test_no_import_from_a_later_stage():
    upward = [f"{m} (line {line}) imports {t}: stage {stage(m) or 'top'} is left of {stage(t)}"
              for m, targets in graph().items() for t, line in sorted(targets.items())
              if ORDER[stage(t)] > ORDER[stage(m)]]
    assert not upward, "imports that run from an earlier stage to a later one:\n" + "\n".join(upward)


def find_cycle(edges: dict[str, dict[str, int]]) -> list[str] | None:
    """One import circle of ``edges`` (depth-first search), or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(edges.get(node, {})):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(edges):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def test_no_import_circle():
    cycle = find_cycle(graph())
    assert cycle is None, "an import circle: " + " -> ".join(cycle)


def test_the_walk_sees_imports_inside_functions(tmp_path):
    """The checks are only as good as the walk: a function-level import and a relative one are found."""
    src = "def f():\n    from ..sim import run_episode\n    from . import measures\n"
    path = tmp_path / "x.py"
    path.write_text(src)
    known = {"gentlegrasp_min.sim", "gentlegrasp_min.contact", "gentlegrasp_min.contact.measures"}
    found = {t for t, _ in imports_of("gentlegrasp_min.contact.x", path, known)}
    assert found == {"gentlegrasp_min.sim", "gentlegrasp_min.contact.measures"}
    assert find_cycle({"a": {"b": 1}, "b": {"a": 2}}) == ["a", "b", "a"]
    assert find_cycle({"a": {"b": 1}, "b": {}}) is None
