"""The import graphs of the package and both crates, drawn and checked for circles.

    python tools/import_graph.py [--out docs/img]

writes ``import-graph-python.png`` (qcsac's subpackages and top-level modules in the
layers of pyproject.toml's import-linter contract, which ``lint-imports`` enforces) and
``module-graph-vehicle_sim.png``, ``module-graph-py_bindings.png`` (each crate's modules,
one per file, in rows by their depth of dependencies). Every arrow points down a row;
``tests/test_architecture_layers.py`` asserts it and that no graph has a circle.

A Rust module depends on another where it names it: ``use`` declarations, paths through
``crate::``, ``super::`` or ``self::``, and a parent's uses of its child modules.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CRATES = ("vehicle_sim", "py_bindings")

Graph = dict[str, set[str]]


def python_layers() -> list[list[str]]:
    """The layers of the import-linter contract, top first, each a list of names."""
    from importlinter import api

    for contract in api.read_configuration()["contracts_options"]:
        if contract["type"] == "layers":
            return [re.split(r"\s*[|:]\s*", layer.strip()) for layer in contract["layers"]]
    raise RuntimeError("pyproject.toml has no import-linter layers contract")


def python_graph() -> Graph:
    """qcsac's top-level units (subpackages and modules; ``qcsac`` is its ``__init__``) → those they import."""
    import grimp

    graph = grimp.build_graph("qcsac", cache_dir=None)

    def unit(module: str) -> str:
        parts = module.split(".")
        return parts[1] if len(parts) > 1 else "qcsac"

    units: Graph = {}
    for module in graph.modules:
        units.setdefault(unit(module), set())
        for imported in graph.find_modules_directly_imported_by(module):
            if unit(imported) != unit(module):
                units[unit(module)].add(unit(imported))
    return units


def python_module_graph() -> Graph:
    """Every qcsac module → the qcsac modules it imports, less a package's imports of its
    own modules (an ``__init__`` re-exporting them is the one arrow down from a parent)."""
    import grimp

    graph = grimp.build_graph("qcsac", cache_dir=None)
    return {
        m: {t for t in graph.find_modules_directly_imported_by(m) if not t.startswith(m + ".")} for m in graph.modules
    }


def _rust_modules(src: Path) -> dict[str, Path]:
    """``a::b`` → its file, for every file of a crate's ``src`` (``lib`` is the crate root)."""
    modules = {}
    for path in sorted(src.rglob("*.rs")):
        parts = list(path.relative_to(src).with_suffix("").parts)
        if parts[-1] == "mod":
            parts.pop()
        modules["::".join(parts)] = path
    return modules


def _use_paths(text: str) -> list[tuple[str, str]]:
    """Every path a ``use`` declaration names, its brace groups expanded, with the name it
    is bound to (its last segment, or what follows ``as``)."""
    paths = []

    def expand(prefix: str, tree: str) -> None:
        tree = tree.strip()
        head, brace, rest = tree.partition("{")
        if not brace:
            path, _, alias = tree.partition(" as ")
            path = prefix + path.strip()
            paths.append((path, alias.strip() or path.split("::")[-1]))
            return
        body = rest[: rest.rfind("}")]
        depth, start = 0, 0
        for i, ch in enumerate(body + ","):
            depth += ch == "{"
            depth -= ch == "}"
            if ch == "," and depth == 0:
                if body[start:i].strip():
                    expand(prefix + head.strip(), body[start:i])
                start = i + 1

    for tree in re.findall(r"\buse\s+([^;]+);", text):
        expand("", " ".join(tree.split()))
    return paths


def _relative(name: str, text: str) -> list[str]:
    """Every path in ``text`` that starts with the bare ``name`` (not inside another path)."""
    return re.findall(rf"(?<![:\w])({name}(?:::\w+)+)", text)


def rust_graph(crate: str) -> Graph:
    """The module graph of one of the workspace's crates."""
    return crate_graph(ROOT / "crates" / crate / "src")


def crate_graph(src: Path) -> Graph:
    """The modules of the crate in ``src`` (``lib`` its root) → the modules of the same crate
    they name: through ``use`` declarations, ``crate::``/``super::``/``self::`` paths, paths
    through the module's child modules, and paths through a module a ``use`` brought in."""
    modules = _rust_modules(src)
    graph: Graph = {m: set() for m in modules}
    for module, path in modules.items():
        text = _without_tests(re.sub(r"//[^\n]*", "", path.read_text()))
        here = [] if module == "lib" else module.split("::")
        children = re.findall(r"^\s*(?:pub(?:\([^)]*\))?\s+)?mod\s+(\w+)\s*;", text, re.M)

        uses = _use_paths(text)
        paths = [p for p, _ in uses] + re.findall(r"\b((?:crate|super|self)(?:::\w+)+)", text)
        paths += [p for child in children for p in _relative(child, text)]
        named = [_absolute(p, here, children) for p in paths]
        # A module brought in by `use` (`use crate::tire;` then `tire::lanes::f()`).
        for p, alias in uses:
            used = _absolute(p, here, children)
            if used is not None and "::".join(used) in modules and alias not in children:
                named += [used + q.split("::")[1:] for q in _relative(alias, text)]
        for segments in named:
            if segments is None:
                continue  # another crate's path
            target = _longest_module(segments, modules)
            if target != module:
                graph[module].add(target)
    return graph


def _absolute(path: str, here: list[str], children: list[str]) -> list[str] | None:
    """The crate-rooted segments of ``path`` named in module ``here`` (None: another crate's)."""
    segments = path.replace(" ", "").split("::")
    if segments[0] == "crate":
        return segments[1:]
    if segments[0] in ("super", "self"):
        base = list(here)
        while segments and segments[0] in ("super", "self"):
            if segments.pop(0) == "super" and base:  # lib.rs: `super` of an inline module
                base.pop()
        return base + segments
    if segments[0] in children:
        return here + segments
    return None


def _longest_module(segments: list[str], modules: dict[str, Path]) -> str:
    """The module a path ends in: its longest prefix that is a module, else the crate root."""
    for n in range(len(segments), 0, -1):
        name = "::".join(segments[:n])
        if name in modules:
            return name
    return "lib"


def _without_tests(text: str) -> str:
    """``text`` less its ``#[cfg(test)]`` modules: unit tests are not the architecture."""
    while match := re.search(r"#\[cfg\([^\]]*\btest\b[^\]]*\]\s*mod\s+\w+\s*\{", text):
        depth, end = 1, match.end()
        while depth:
            depth += {"{": 1, "}": -1}.get(text[end], 0)
            end += 1
        text = text[: match.start()] + text[end:]
    return text


def cycles(graph: Graph) -> list[list[str]]:
    """One circle per back edge a depth-first search meets (none in an acyclic graph)."""
    found: list[list[str]] = []
    state = dict.fromkeys(graph, 0)
    stack: list[str] = []

    def visit(node: str) -> None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                found.append([*stack[stack.index(nxt) :], nxt])
            elif state.get(nxt) == 0:
                visit(nxt)
        state[node] = 2
        stack.pop()

    for node in sorted(graph):
        if state[node] == 0:
            visit(node)
    return found


def depth_rows(graph: Graph) -> list[list[str]]:
    """Rows top first: a module's row is one above the highest row of what it depends on."""
    depth: dict[str, int] = {}

    def level(node: str) -> int:
        if node not in depth:
            depth[node] = 1 + max((level(t) for t in graph[node]), default=-1)
        return depth[node]

    for node in graph:
        level(node)
    rows = [sorted(n for n in graph if depth[n] == d) for d in range(max(depth.values()) + 1)]
    return rows[::-1]


def arrows_up(graph: Graph, rows: list[list[str]]) -> list[tuple[str, str]]:
    """Arrows from a row to the same row or one above it (none in a layered drawing)."""
    row = {node: i for i, names in enumerate(rows) for node in names}
    return [(a, b) for a, targets in graph.items() for b in targets if row[b] <= row[a]]


def python_rows(graph: Graph) -> list[list[str]]:
    """The package's rows: its ``__init__``, then the contract's layers."""
    return [["qcsac"], *[[u for u in layer if u in graph] for layer in python_layers()]]


def draw(graph: Graph, rows: list[list[str]], title: str, path: Path, into_last_row: bool = True) -> None:
    """A layered drawing: rows top to bottom, arrows downward, ordered to cross little.
    ``into_last_row=False`` leaves out the arrows into the bottom row (foundations that
    every row may use), which would hide the rest."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import FancyArrowPatch

    rows = [list(r) for r in rows]
    for _ in range(4):  # barycentre sweeps: each node under the mean of its neighbours
        for i in range(1, len(rows)):
            pos = {n: k / max(1, len(rows[i - 1]) - 1) for k, n in enumerate(rows[i - 1])}
            rows[i].sort(key=lambda n: _mean([pos[a] for a in pos if n in graph[a]], 0.5))
        for i in range(len(rows) - 2, -1, -1):
            pos = {n: k / max(1, len(rows[i + 1]) - 1) for k, n in enumerate(rows[i + 1])}
            rows[i].sort(key=lambda n: _mean([pos[t] for t in sorted(graph[n]) if t in pos], 0.5))
    width = max(len(r) for r in rows)
    xy = {}
    for i, names in enumerate(rows):
        for k, name in enumerate(names):
            xy[name] = ((k + 0.5) * width / len(names), -i)
    fig, ax = plt.subplots(figsize=(max(8.0, 1.9 * width), 1.25 * len(rows) + 1.2))
    last = set(rows[-1])
    for a, targets in sorted(graph.items()):
        for b in sorted(targets):
            if b in last and not into_last_row:
                continue
            ax.add_patch(
                FancyArrowPatch(
                    xy[a],
                    xy[b],
                    arrowstyle="-|>",
                    mutation_scale=10,
                    color="#5b6b7f",
                    alpha=0.45,
                    lw=0.9,
                    shrinkA=12,
                    shrinkB=12,
                    connectionstyle="arc3,rad=0.04",
                )
            )
    for name, (x, y) in xy.items():
        ax.text(
            x,
            y,
            name,
            ha="center",
            va="center",
            fontsize=11,
            bbox={"boxstyle": "round,pad=0.35", "fc": "#eef3fa", "ec": "#34495e"},
        )
    ax.set_xlim(-0.2, width + 0.2)
    ax.set_ylim(-len(rows) + 0.4, 0.6)
    ax.axis("off")
    ax.set_title(title, fontsize=13)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90, metadata={"Software": None})  # the same bytes every time
    plt.close(fig)


def _mean(values: list[float], default: float) -> float:
    return sum(values) / len(values) if values else default


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python tools/import_graph.py", description=__doc__)
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "img", help="folder of the PNGs")
    args = parser.parse_args(argv)
    graph = python_graph()
    draw(
        graph,
        python_rows(graph),
        "qcsac: who imports whom, in the import-linter contract's layers\n"
        "(the bottom row is imported from every row; those arrows are left out)",
        args.out / "import-graph-python.png",
        into_last_row=False,
    )
    for crate in CRATES:
        rust = rust_graph(crate)
        draw(rust, depth_rows(rust), f"{crate}: which module names which", args.out / f"module-graph-{crate}.png")


if __name__ == "__main__":
    main()
