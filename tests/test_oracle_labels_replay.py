"""The avoidability oracle: its labels are the evaluated scenarios, each ``avoidable``
label's actions replay to success bit for bit in the evaluation's own env, an
impossible scenario is not found, labels are cached, and evaluation splits failures
by them."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from qcsac.oracle import manoeuvres
from qcsac.oracle.cem import CemSettings
from qcsac.oracle.labels import (
    PACKAGED_DIR,
    Labels,
    find_labels,
    label_scenarios,
    label_test_scenarios,
    load_labels,
    replay,
)
from qcsac.oracle.replay import roll_out
from qcsac.scoring import EVAL_SEED_BASE, evaluation_batch, evaluation_scenarios, split_by_avoidability
from qcsac.sim import Outcome, config_digest, default_config

EPISODES = 6
POLICY = Path(__file__).resolve().parents[1] / "results" / "v0" / "first-run" / "qcsac-0"
"""A committed policy (what it scores does not matter here, only that it is a policy)."""
SMALL_CEM = CemSettings(candidates=8, iterations=2)


@pytest.fixture(scope="module")
def labels() -> Labels:
    return label_scenarios(evaluation_scenarios(EPISODES, 0), seed=0, cem_settings=SMALL_CEM, threads=1, benchmark="v3")


def test_labels_are_the_evaluated_scenarios(labels: Labels) -> None:
    assert [label.scenario for label in labels.labels] == evaluation_scenarios(EPISODES, 0)
    assert [label.episode for label in labels.labels] == list(range(EPISODES))
    assert labels.avoidable.any(), "some of six default scenarios are avoidable"


def test_each_found_sequence_succeeds_bit_for_bit_in_the_evaluation_env(labels: Labels) -> None:
    # The evaluation's batch plays test episode k in env k, unpinned: the labels' actions
    # must give the same success there, on the same step, reaching the same observation.
    sim, _ = evaluation_batch(EPISODES, EVAL_SEED_BASE + 0, benchmark="v3")
    found = [label for label in labels.labels if label.avoidable]
    length = max(len(label.actions) for label in found if label.actions is not None)
    plan = np.zeros((length, EPISODES, 2), dtype=np.float32)
    for label in found:
        assert label.actions is not None
        plan[: len(label.actions), label.episode] = label.actions
    outcome = np.zeros(EPISODES, dtype=np.int8)
    final = np.zeros((EPISODES, sim.observation_size), dtype=np.float32)
    step = np.zeros(EPISODES, dtype=np.int64)
    for t in range(length):
        _, _, _, _, info = sim.step(plan[t])
        ended = (info["outcome"] != 0) & (outcome == 0)
        outcome[ended], final[ended], step[ended] = info["outcome"][ended], info["final_obs"][ended], t + 1
    for label in found:
        assert label.actions is not None
        k = label.episode
        assert outcome[k] == Outcome.SUCCESS and step[k] == len(label.actions)
        assert hashlib.sha256(final[k].tobytes()).hexdigest() == label.final_obs_sha256


def test_replay_of_a_label_file_round_trip(labels: Labels, tmp_path: Path) -> None:
    path = tmp_path / "labels.json"
    labels.save(path)
    again = load_labels(path)
    assert again.avoidable.tolist() == labels.avoidable.tolist()
    found = [label for label in again.labels if label.avoidable]
    outcome, steps, _ = replay(found, threads=1, benchmark="v3")
    assert (outcome == Outcome.SUCCESS).all()
    assert steps.tolist() == [len(label.actions) for label in found if label.actions is not None]


def test_an_obstacle_at_the_plate_is_not_found_and_an_easy_one_is_avoidable() -> None:
    impossible = {"kick_impulse": 1400.0, "obstacles": [{"distance": 0.5, "lane": 1}], "ego_lane": 1}
    easy = {"kick_impulse": 0.0, "obstacles": [{"distance": 40.0, "lane": 1}], "ego_lane": 1}
    small = CemSettings(candidates=4, iterations=1)
    result = label_scenarios([impossible, easy], cem_settings=small, threads=1, benchmark="v3")
    assert result.avoidable.tolist() == [False, True]
    assert result.labels[1].method == "bank"
    assert result.summary()["not_found"] == 1


def test_a_bank_manoeuvre_changes_to_its_target_lane() -> None:
    config = default_config()
    pin = {"kick_impulse": 0.0, "obstacles": [], "ego_lane": 1}
    plan = [manoeuvres.Manoeuvre(lane, 0.0, 0.04, 0.0, 0.0) for lane in (0, 2)]
    r = roll_out([pin, pin], manoeuvres.controller(plan, np.array([1, 1]), config), 80, threads=1, benchmark="v3")
    # Lane 0 is to the right (d < 0), lane 2 to the left, 3.5 m from the start; after 4 s
    # the car holds the new lane's centre.
    assert r.d_end[0] == pytest.approx(-3.5, abs=0.3) and r.d_end[1] == pytest.approx(3.5, abs=0.3)
    assert (r.outcome == Outcome.SUCCESS).all() or (r.outcome == Outcome.RUNNING).all()


def test_labels_are_cached_by_config_seed_and_count(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("QCSAC_CACHE", str(tmp_path))
    first, path = label_test_scenarios(2, 0, cem_settings=SMALL_CEM, threads=1, benchmark="v3")
    assert path.parent == tmp_path and path.is_file()
    stamp = path.stat().st_mtime_ns
    second, again = label_test_scenarios(2, 0, cem_settings=SMALL_CEM, threads=1, benchmark="v3")
    assert again == path and path.stat().st_mtime_ns == stamp
    assert second.avoidable.tolist() == first.avoidable.tolist()
    _, other = label_test_scenarios(2, 1, cem_settings=SMALL_CEM, threads=1, benchmark="v3")
    assert other != path
    # Each version's labels are its own file: the version is in the digest the name carries.
    v2, v2_path = label_test_scenarios(2, 0, cem_settings=SMALL_CEM, threads=1, benchmark="v2")
    assert v2_path != path and v2.config_digest != first.config_digest


def test_split_by_avoidability_counts_by_hand() -> None:
    outcomes = [Outcome.SUCCESS, Outcome.COLLISION, Outcome.COLLISION, Outcome.SPIN, Outcome.SUCCESS]
    avoidable = np.array([True, True, False, False, False])
    split = split_by_avoidability(outcomes, avoidable, benchmark="v2")
    assert "no_grip" not in split["failures"]
    assert split_by_avoidability(outcomes, avoidable, benchmark="v3")["failures"]["no_grip"] == {
        "avoidable": 0,
        "not_found": 0,
    }
    assert split["avoidable"] == 2
    assert split["success_among_avoidable"] == 0.5
    assert split["success_on_not_found"] == 1
    assert split["failures"]["collision"] == {"avoidable": 1, "not_found": 1}
    assert split["failures"]["spin"] == {"avoidable": 0, "not_found": 1}
    assert split["failures"]["stalled"] == {"avoidable": 0, "not_found": 0}


def _run(env: dict[str, str], *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, *args], capture_output=True, text=True, timeout=240, check=False, env=os.environ | env
    )


@pytest.mark.slow
def test_oracle_and_evaluate_command_lines(tmp_path: Path) -> None:
    env = {"QCSAC_CACHE": str(tmp_path / "cache")}

    def run(*args: str) -> subprocess.CompletedProcess[str]:
        return _run(env, *args)

    summary = tmp_path / "oracle.json"
    r = run(
        "-m",
        "qcsac.oracle",
        "--episodes",
        "3",
        "--seed",
        "0",
        "--cem-candidates",
        "4",
        "--cem-iterations",
        "1",
        "--threads",
        "1",
        "--benchmark",
        "v2",
        "--json",
        str(summary),
        "--out",
        str(tmp_path / "l.json"),
    )
    assert r.returncode == 0, r.stderr
    s = json.loads(summary.read_text())
    assert s["episodes"] == 3 and s["avoidable"] + s["not_found"] == 3
    policy = POLICY
    out = tmp_path / "eval.json"
    evaluate = ["-m", "qcsac.evaluate", str(policy), "--episodes", "3"]
    r = run(*evaluate, "--seed", "0", "--oracle", str(tmp_path / "l.json"), "--json", str(out))
    assert r.returncode == 0, r.stderr
    e = json.loads(out.read_text())
    assert e["oracle"]["avoidable"] == s["avoidable"]
    assert sum(v["avoidable"] + v["not_found"] for v in e["oracle"]["failures"].values()) == e["fail"]
    # The JSON names what the score is of: benchmark, scenarios, simulator and weights.
    # The policy trained on v2 (by omission: before versions were named) and is scored there.
    assert e["benchmark"] == "v2" and e["eval_seed"] == 0 and e["episodes"] == 3
    assert "no_grip" not in e["outcomes"]
    assert e["sim_seed"] == EVAL_SEED_BASE and e["config_digest"] == config_digest(benchmark="v2")
    assert e["policy_sha256"] == hashlib.sha256((policy / "policy.pt").read_bytes()).hexdigest()
    assert e["scenario_settings"]["scenario"] == default_config()["scenario"]
    # Labels that cover more episodes serve the first ones.
    r = run(*evaluate[:-1], "2", "--seed", "0", "--oracle", str(tmp_path / "l.json"), "--json", str(out))
    assert r.returncode == 0, r.stderr
    assert json.loads(out.read_text())["oracle"]["avoidable"] == sum(s_["avoidable"] for s_ in _labels(tmp_path)[:2])
    # Labels of another seed, of too few episodes, or of another simulator are refused in one line.
    for args, words in (
        (("--seed", "1"), "do not cover"),
        (("--episodes", "4"), "do not cover"),
        (("--config", '{"road": {"friction": 0.6}}'), "another simulator"),
        (("--benchmark", "v3"), "not benchmark v3"),
    ):
        r = run(*evaluate, *args, "--oracle", str(tmp_path / "l.json"))
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and words in r.stderr, r.stderr
    # Without labels, evaluate says so in one line and scores all the same.
    r = run(*evaluate, "--seed", "7", "--json", str(out))
    assert r.returncode == 0 and "oracle: no labels" in r.stderr and "oracle" not in json.loads(out.read_text())


def _labels(tmp_path: Path) -> list[dict[str, bool]]:
    return [{"avoidable": x["avoidable"]} for x in json.loads((tmp_path / "l.json").read_text())["labels"]]


@pytest.mark.slow
def test_the_default_test_sets_labels_ship_with_the_package(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # An empty cache: evaluate still finds the packaged labels of seed 0, for any count up to 500.
    monkeypatch.setenv("QCSAC_CACHE", str(tmp_path))
    found = find_labels(0, 500, benchmark="v2")
    assert found is not None and found[1].parent == PACKAGED_DIR
    labels, _ = found
    assert labels.config_digest == config_digest(benchmark="v2") and len(labels.labels) == 500
    assert 0.80 <= labels.avoidable.mean() <= 0.88
    first = find_labels(0, 40, benchmark="v2")
    assert first is not None and first[0].avoidable.tolist() == labels.avoidable[:40].tolist()
    # Their actions replay to success in the evaluation's scenarios (a sample of them).
    sample = [label for label in labels.labels if label.avoidable][::20]
    outcome, steps, final = replay(sample, threads=1, benchmark="v2")
    assert (outcome == Outcome.SUCCESS).all()
    assert steps.tolist() == [len(label.actions) for label in sample if label.actions is not None]
    assert [hashlib.sha256(f.tobytes()).hexdigest() for f in final] == [label.final_obs_sha256 for label in sample]
    r = _run({"QCSAC_CACHE": str(tmp_path)}, "-m", "qcsac.evaluate", str(POLICY), "--episodes", "5", "--json",
             str(tmp_path / "e.json"))  # fmt: skip
    assert r.returncode == 0, r.stderr
    e = json.loads((tmp_path / "e.json").read_text())
    assert e["oracle"]["avoidable"] == int(labels.avoidable[:5].sum())
    assert e["oracle"]["labels"].endswith(".json.gz")


@pytest.mark.slow
def test_evaluate_videos_show_the_evaluated_episodes(tmp_path: Path) -> None:
    policy = POLICY
    out, videos = tmp_path / "eval.json", tmp_path / "videos"
    evaluate = ["-m", "qcsac.evaluate", str(policy), "--episodes", "3", "--video", str(videos)]
    r = _run(
        {},
        *evaluate,
        "--seed",
        "0",
        "--no-oracle",
        "--video-episodes",
        "2",
        "--video-format",
        "gif",
        "--json",
        str(out),
    )
    assert r.returncode == 0, r.stderr
    e = json.loads(out.read_text())
    assert len(e["episode_outcomes"]) == 3
    names = sorted(p.name for p in videos.iterdir())
    assert len(names) == 2
    for name in names:
        _, k, outcome = name.removesuffix(".gif").split("-")
        assert e["episode_outcomes"][int(k)] == outcome
    # A folder with videos in it is never written over.
    r = _run({}, *evaluate)
    assert r.returncode == 2 and "not empty" in r.stderr
