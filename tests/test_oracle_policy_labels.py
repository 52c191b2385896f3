"""The oracle's third label source: a committed policy's success where the search found
nothing becomes a label that replays open-loop to that success, with its provenance, and
looking labels up merges it in; a study's scores are re-split under it without replay."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from qcsac._io import file_digest
from qcsac.evaluate import main as evaluate_main
from qcsac.oracle.labels import (
    Label,
    find_labels,
    find_search_labels,
    load_policy_labels,
    policy_labels_path,
    replay,
)
from qcsac.oracle.policy_labels import policy_successes, save_policy_labels
from qcsac.policy import load_policy
from qcsac.run_folder import POLICY, score_file_name
from qcsac.sim import Outcome

ROOT = Path(__file__).resolve().parents[1]
TRAINED = ROOT / "results" / "v0" / "first-run" / "qcsac-0"
EPISODES = 20


@pytest.mark.slow
def test_a_policys_success_where_the_search_failed_is_a_label_that_replays(tmp_path: Path) -> None:
    run = tmp_path / "run"
    run.mkdir()
    shutil.copy(TRAINED / POLICY, run / POLICY)
    score = run / score_file_name(0, EPISODES)
    assert evaluate_main([str(run), "--episodes", str(EPISODES), "--no-oracle", "--json", str(score)]) == 0
    outcomes = json.loads(score.read_text())["episode_outcomes"]
    won = [k for k, o in enumerate(outcomes) if o == "success"]
    assert won, "the committed policy succeeds somewhere in the first 20 test episodes"
    found = find_search_labels(0, EPISODES, benchmark="v2")
    assert found is not None
    search, path = found
    k = won[0]
    # Pretend the search had found no way through scenario k.
    search.labels[k] = Label(k, search.labels[k].scenario, False)
    extra = policy_successes(search, [run], load_policy, EPISODES, 0, threads=1, benchmark="v2")
    assert [label.episode for label in extra] == [k]
    (label,) = extra
    assert label.method == "policy" and label.source is not None
    assert label.source["run"] == str(run) and label.source["policy_sha256"] == file_digest(run / POLICY)
    outcome, steps, _ = replay(extra, threads=1, benchmark="v2")
    assert outcome[0] == Outcome.SUCCESS and steps[0] == len(label.actions if label.actions is not None else [])
    merged = search.with_policy_labels(extra, tmp_path / "p.json")
    assert merged.avoidable[k] and merged.summary()["by_method"]["policy"] == 1
    assert merged.merged == [str(tmp_path / "p.json")]
    # Saved and loaded back, bit for bit; refused for labels of another seed.
    out = tmp_path / policy_labels_path(path).name
    save_policy_labels(out, search, extra)
    (again,) = load_policy_labels(out, search)
    assert again.to_dict() == label.to_dict()
    search.seed = 1
    with pytest.raises(ValueError, match="another simulator or seed"):
        load_policy_labels(out, search)


def test_the_packaged_labels_include_scenario_103_proved_by_a_learner() -> None:
    found = find_labels(0, 500, benchmark="v2")
    assert found is not None
    labels, _ = found
    assert labels.summary()["avoidable"] == 418 and labels.summary()["by_method"]["policy"] == 1
    proved = labels.labels[103]
    assert proved.avoidable and proved.method == "policy" and proved.source is not None
    assert proved.source["run"].startswith("results/study-v2/runs/")
    search = find_search_labels(0, 500, benchmark="v2")
    assert search is not None and search[0].summary()["avoidable"] == 417, "the search's own file is unchanged"


def test_relabel_re_splits_a_score_without_replaying_it(tmp_path: Path) -> None:
    from qcsac.study.__main__ import main as study_main

    run = tmp_path / "bcsac-s4"
    shutil.copytree(ROOT / "results" / "study-v2" / "runs" / "bcsac-s4-5a8727", run)
    score = run / score_file_name(0, 500)
    body = json.loads(score.read_text())
    stale = body | {"oracle": body["oracle"] | {"avoidable": 417, "success_on_not_found": 1}}
    score.write_text(json.dumps(stale))
    assert study_main([str(tmp_path), "--relabel", "--json", str(tmp_path / "s.json")]) == 0
    oracle = json.loads(score.read_text())["oracle"]
    assert oracle["avoidable"] == 418 and oracle["success_on_not_found"] == 0
    assert oracle["success_on_avoidable"] == body["success"] and oracle["policy_labels"]
    assert json.loads(score.read_text())["episode_returns"] == body["episode_returns"], "nothing else changes"
