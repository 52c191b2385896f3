"""The architecture: the package's units sit in the layers of pyproject.toml's
import-linter contract with every import pointing down, nothing imports the package's
``__init__``, no module graph (package or crates) has a circle, and the SIMD modules know
no physics. The graphs are ``tools/import_graph.py``'s, the ones docs/architecture.md draws."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _tool() -> ModuleType:
    spec = importlib.util.spec_from_file_location("import_graph", ROOT / "tools" / "import_graph.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["import_graph"] = module
    spec.loader.exec_module(module)
    return module


ig = _tool()
pytest.importorskip("grimp")


def test_every_unit_of_the_package_sits_in_a_layer_and_imports_only_below_it() -> None:
    graph = ig.python_graph()
    rows = ig.python_rows(graph)
    placed = [u for row in rows for u in row]
    assert sorted(placed) == sorted(graph), "a unit missing from pyproject's layers (or listed twice)"
    assert len(graph) > 20
    assert ig.arrows_up(graph, rows) == []


def test_nothing_imports_the_package_init() -> None:
    import grimp

    graph = grimp.build_graph("qcsac", cache_dir=None)
    assert graph.find_modules_that_directly_import("qcsac") == set()


def test_no_module_graph_has_a_circle() -> None:
    assert ig.cycles(ig.python_graph()) == []
    for crate in ig.CRATES:
        graph = ig.rust_graph(crate)
        assert len(graph) > 5
        assert ig.cycles(graph) == [], crate
        assert ig.arrows_up(graph, ig.depth_rows(graph)) == []


def test_the_simd_modules_know_no_physics() -> None:
    graph = ig.rust_graph("vehicle_sim")
    simd = {m for m in graph if m == "simd" or m.startswith("simd::")}
    assert simd == {"simd", "simd::lanes", "simd::x86"}
    for module in simd:
        assert graph[module] <= simd, (module, graph[module])
    assert "tire::params" in graph["tire::lanes"] and "tire" not in graph["tire::lanes"]


def test_the_tool_finds_circles_and_arrows_up() -> None:
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}}
    assert ig.cycles(graph) == [["a", "b", "c", "a"]]
    layered = {"top": {"bottom"}, "bottom": set()}
    assert ig.arrows_up(layered, [["top"], ["bottom"]]) == []
    assert ig.arrows_up(layered, [["bottom"], ["top"]]) == [("top", "bottom")]


def test_rust_paths_resolve_through_braces_super_and_children() -> None:
    assert sorted(ig._use_paths("use crate::{a::{B, c::D}, e as f};")) == ["crate::a::B", "crate::a::c::D", "crate::e"]
    text = "#[cfg(test)]\nmod tests { use super::*; fn f() { crate::x::y(); } }\nfn g() {}"
    assert "crate::x" not in ig._without_tests(text) and "fn g" in ig._without_tests(text)
