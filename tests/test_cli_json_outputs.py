"""The command lines write the JSON they promise."""

from __future__ import annotations

import json
from pathlib import Path

from qcsac import rollout
from qcsac.bench import simulator as bench
from qcsac.sim import Outcome


def test_rollout_table(tmp_path: Path, capsys: object) -> None:
    out = tmp_path / "rollout.json"
    assert rollout.main(["--episodes", "8", "--seed", "0", "--json", str(out)]) == 0
    tables = json.loads(out.read_text())
    assert set(tables) == {"zero", "random"}
    for table in tables.values():
        assert table["episodes"] == 8
        assert sum(table["outcomes"].values()) == 8
        assert set(table["outcomes"]) == {o.label for o in Outcome if o is not Outcome.RUNNING}


def test_bench_json(tmp_path: Path) -> None:
    out = tmp_path / "bench.json"
    rust = tmp_path / "rust.json"
    rust.write_text(json.dumps({"sim": [{"num_envs": 64, "threads": 1, "env_steps_per_s": 1000.0}]}))
    assert bench.main(["--seconds", "0.02", "--threads", "1", "--json", str(out), "--compare", str(rust)]) == 0
    summary = json.loads(out.read_text())
    assert [row["num_envs"] for row in summary["sim"]] == list(bench.BATCH_SIZES)
    assert all(row["threads"] == 1 and row["env_steps_per_s"] > 0 for row in summary["sim"])
    assert summary["gym_env"]["env_steps_per_s"] > 0
    assert summary["vs_rust"][0]["num_envs"] == 64
