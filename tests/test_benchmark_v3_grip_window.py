"""Contract: benchmark v3's grip window closes v2's one audited hole, through gymnasium.

The audit's centre-lane weave (docs/benchmark.md, reward audit): a car that follows the
oracle past every obstacle, heads back to the centre lane and weaves 4° every second
breaks its grip streak again and again. Under ``qcsac/OversteerAvoidance-v2`` it runs to
the 30 s timeout, earning more than succeeding would; under ``-v3`` the same actions end
``no_grip`` (−50) exactly 150 steps after the step in which the rear passed the last
obstacle, every step before that the same as v2's.
"""

from __future__ import annotations

import json
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import qcsac  # noqa: F401  (registers the ids)
from qcsac._sim import benchmarks
from qcsac.envs import ENV_ID, ENV_IDS
from qcsac.oracle.audit import AfterPassDriver, Behaviour, pass_steps
from qcsac.oracle.labels import Label, find_labels
from qcsac.sim import default_config

GRIP_WINDOW = 150
WEAVE = Behaviour("start-lane-weave-4deg-1s", weave_deg=4.0, weave_period=1.0, start_lane=True)


@pytest.fixture(scope="module")
def weaves() -> list[tuple[Label, int]]:
    """Four avoidable test scenarios (v2's packaged labels) and the step each passes its last obstacle."""
    found = find_labels(0, 500, benchmark="v2")
    assert found is not None
    labels = [label for label in found[0].labels if label.avoidable][:4]
    passing = pass_steps(labels, default_config(), threads=1, benchmark="v2")
    return list(zip(labels, passing.tolist()))


def drive(env_id: str, label: Label, passing: int) -> tuple[list[float], list[dict[str, Any]], bool, bool]:
    """The weave on ``label``'s scenario through ``gymnasium.make(env_id)``: rewards, infos and how it ended."""
    assert label.actions is not None
    env = gym.make(env_id)
    driver = AfterPassDriver([label.actions], np.array([passing]), WEAVE, default_config())
    obs, _ = env.reset(options={"scenario": label.scenario})
    driver.start(np.zeros(1, dtype=np.int64), obs[None])
    rewards, infos = [], []
    while True:
        obs, reward, terminated, truncated, info = env.step(driver(obs[None])[0])
        rewards.append(float(reward))
        infos.append(info)
        if terminated or truncated:
            env.close()
            return rewards, infos, terminated, truncated


def test_both_versions_are_registered_and_v3_is_for_new_work() -> None:
    assert (
        ENV_IDS
        == ("qcsac/OversteerAvoidance-v2", "qcsac/OversteerAvoidance-v3")
        == tuple(f"qcsac/OversteerAvoidance-{b}" for b in benchmarks())
    )
    assert ENV_ID == "qcsac/OversteerAvoidance-v3"
    for env_id in ENV_IDS:
        env = gym.make(env_id)
        assert env.unwrapped.benchmark == env_id.rsplit("-", 1)[1]  # type: ignore[attr-defined]
        env.close()


def test_the_centre_lane_weave_times_out_under_v2_and_ends_no_grip_under_v3(weaves: list[tuple[Label, int]]) -> None:
    for label, passing in weaves:
        v2, v2_infos, v2_terminated, v2_truncated = drive("qcsac/OversteerAvoidance-v2", label, passing)
        assert v2_truncated and not v2_terminated and v2_infos[-1]["outcome"] == "timeout"
        assert len(v2) == 600
        v3, v3_infos, v3_terminated, v3_truncated = drive("qcsac/OversteerAvoidance-v3", label, passing)
        assert v3_terminated and not v3_truncated and v3_infos[-1]["outcome"] == "no_grip"
        assert len(v3) == passing + GRIP_WINDOW, (label.episode, passing, len(v3))
        assert v3_infos[-1]["reward_terms"]["term"] == -50.0
        # Every step before the window closes is v2's, step for step.
        assert v3[:-1] == v2[: len(v3) - 1]
        # v2's weave out-earns the −50 end that v3 gives it by far.
        assert sum(v2) > sum(v3) + 100.0


def test_rescoring_a_committed_v2_study_policy_on_v2_is_unchanged() -> None:
    """v3 beside v2 changes nothing of v2: a committed study score's first 100 test episodes
    replay to the same outcomes, the same simulator digest and (on the CPU it was scored on;
    docs/learners.md, reproducibility) the same returns, bit for bit."""
    from pathlib import Path

    from qcsac.learn.hardware import capability
    from qcsac.policy import load_policy, trained_benchmark
    from qcsac.scoring import score

    run = Path(__file__).resolve().parents[1] / "results" / "study-v2" / "runs" / "qcsac-no-qnfd-s1-5a8727"
    committed = json.loads((run / "test-eval-s0-n500.json").read_text())
    assert trained_benchmark(run) == "v2" and committed["benchmark"] == "v2"
    again, _ = score(load_policy(run), run, 100, 0, None, 1, None, benchmark="v2")
    assert again["config_digest"] == committed["config_digest"]
    assert again["episode_outcomes"] == committed["episode_outcomes"][:100]
    assert set(again["outcomes"]) == set(committed["outcomes"]) and "no_grip" not in again["outcomes"]
    here = {k: v for k, v in capability().items() if k in ("cpu", "torch_cpu_capability")}
    if here == committed["scored_on"]:
        assert again["episode_returns"] == committed["episode_returns"][:100]


def test_v3s_labels_ship_with_the_package_and_replay_on_v3(tmp_path: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    """v3's oracle labels of the default test set: the search's 417 and the policy label of
    test scenario 103 (qcsac-full-s4's success there, within the window), 418 in all; a sample
    of their actions replays to success on v3, bit for bit."""
    from qcsac.oracle.labels import PACKAGED_DIR, find_search_labels, replay

    monkeypatch.setenv("QCSAC_CACHE", str(tmp_path))  # an empty cache: the package's files alone
    found = find_labels(0, 500, benchmark="v3")
    assert found is not None and found[1].parent == PACKAGED_DIR
    labels, _ = found
    assert labels.summary()["avoidable"] == 418 and labels.summary()["by_method"]["policy"] == 1
    proved = labels.labels[103]
    assert proved.method == "policy" and proved.source is not None and "qcsac-full-s4" in proved.source["run"]
    search, v2 = find_search_labels(0, 500, benchmark="v3"), find_search_labels(0, 500, benchmark="v2")
    assert search is not None and v2 is not None and search[0].config_digest != v2[0].config_digest
    assert search[0].summary()["avoidable"] == v2[0].summary()["avoidable"] == 417
    sample = [*[label for label in labels.labels if label.avoidable][::40], proved]
    outcome, steps, _ = replay(sample, threads=1, benchmark="v3")
    assert (outcome == 1).all()
    assert steps.tolist() == [len(x.actions) for x in sample if x.actions is not None]


def test_a_run_refuses_demonstrations_of_another_version(tmp_path: Any, capsys: pytest.CaptureFixture[str]) -> None:
    from qcsac.demos import generate, save
    from qcsac.train import main as train_main

    demos = save(tmp_path / "v3.npz", generate(3, seed=0, benchmark="v3"))
    out = tmp_path / "run"
    assert train_main(["--benchmark", "v2", "--demos", str(demos), "--episodes", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "demonstrations of benchmark v3; this run trains on v2" in err, err
    assert not out.exists()


def test_an_id_makes_its_own_version_alone() -> None:
    for env_id in ENV_IDS:
        version = env_id.rsplit("-", 1)[1]
        env = gym.make(env_id, benchmark=version)  # naming the id's own version is fine
        assert env.unwrapped.benchmark == version  # type: ignore[attr-defined]
        env.close()
    with pytest.raises(ValueError, match="qcsac/OversteerAvoidance-v2 is benchmark v2; for v3, make"):
        gym.make("qcsac/OversteerAvoidance-v2", benchmark="v3")
    envs = gym.make_vec("qcsac/OversteerAvoidance-v2", num_envs=2, vectorization_mode="vector_entry_point")
    assert envs.unwrapped.benchmark == "v2"  # type: ignore[attr-defined]
    envs.close()


def test_envs_pickle_with_their_version() -> None:
    import pickle

    env = gym.make("qcsac/OversteerAvoidance-v2").unwrapped
    again = pickle.loads(pickle.dumps(env))
    assert again.benchmark == "v2" and again._sim.benchmark == "v2"
    # A pickle made before versions were named has no benchmark: it was a v2 env.
    state = env.__getstate__()  # type: ignore[attr-defined]
    del state["benchmark"]
    old = type(env).__new__(type(env))
    old.__setstate__(state)  # type: ignore[attr-defined]
    assert old._sim.benchmark == "v2"  # type: ignore[attr-defined]
