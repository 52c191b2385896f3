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
needs_grimp = pytest.mark.skipif(importlib.util.find_spec("grimp") is None, reason="grimp comes with the dev extra")


@needs_grimp
def test_every_unit_of_the_package_sits_in_a_layer_and_imports_only_below_it() -> None:
    graph = ig.python_graph()
    rows = ig.python_rows(graph)
    placed = [u for row in rows for u in row]
    assert sorted(placed) == sorted(graph), "a unit missing from pyproject's layers (or listed twice)"
    assert len(graph) > 20
    assert ig.arrows_up(graph, rows) == []


@needs_grimp
def test_nothing_imports_the_package_init() -> None:
    import grimp

    graph = grimp.build_graph("qcsac", cache_dir=None)
    assert graph.find_modules_that_directly_import("qcsac") == set()


@needs_grimp
def test_the_package_has_no_circle_among_units_or_modules() -> None:
    assert ig.cycles(ig.python_graph()) == []
    modules = ig.python_module_graph()
    assert len(modules) > 80
    assert ig.cycles(modules) == []


def test_the_crates_have_no_circle() -> None:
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
    assert sorted(ig._use_paths("use crate::{a::{B, c::D}, e as f};")) == [
        ("crate::a::B", "B"),
        ("crate::a::c::D", "D"),
        ("crate::e", "f"),
    ]
    text = "#[cfg(test)]\nmod tests { use super::*; fn f() { crate::x::y(); } }\nfn g() {}"
    assert "crate::x" not in ig._without_tests(text) and "fn g" in ig._without_tests(text)


def test_a_circle_through_a_used_module_is_found(tmp_path: Path) -> None:
    # x names tire::lanes through `use crate::tire`, and tire::lanes names x: a circle.
    files = {
        "lib.rs": "mod tire;\nmod x;\n",
        "x.rs": "use crate::tire;\npub fn f() { tire::lanes::g(); }\n",
        "tire/mod.rs": "pub mod lanes;\n",
        "tire/lanes.rs": "pub fn g() { crate::x::f(); }\n",
        "other.rs": "use std::simd::lanes;\nfn h() { ::core::lanes::h(); }\n",
    }
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    graph = ig.crate_graph(tmp_path)
    assert graph["x"] == {"tire", "tire::lanes"} and graph["tire::lanes"] == {"x"}
    assert graph["other"] == set(), "another crate's path is no edge"
    assert ["tire::lanes", "x", "tire::lanes"] in ig.cycles(graph)
