"""qcsac.study: Wilson intervals against hand-computed values, grouping by the settings
runs differ in, pooled counts, stale scores, and the command end to end (two real tiny
training runs scored by qcsac.evaluate, figure and JSON written)."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from qcsac.run_folder import score_file_name
from qcsac.study import group_runs, load_runs, summarize_groups, wilson_interval
from qcsac.study.__main__ import main as study_main
from qcsac.study.stats import iqm_interval
from qcsac.train import main as train_main


def test_wilson_interval_matches_hand_computation() -> None:
    # 0/10: the interval is [0, z²/(n + z²)].
    z2 = 1.959963984540054**2
    assert wilson_interval(0, 10) == pytest.approx((0.0, z2 / (10 + z2)), abs=1e-12)
    # 5/10: symmetric about 1/2, half-width z·sqrt(n/4 + z²/4)/(n + z²).
    half = math.sqrt(z2) * math.sqrt(10 / 4 + z2 / 4) / (10 + z2)
    assert wilson_interval(5, 10) == pytest.approx((0.5 - half, 0.5 + half), abs=1e-12)
    assert wilson_interval(5, 10) == pytest.approx((0.2366, 0.7634), abs=1e-4)  # the textbook value
    lo, hi = wilson_interval(71, 500)
    assert lo < 71 / 500 < hi and hi - lo < 0.07
    assert wilson_interval(10, 10)[1] == 1.0 and wilson_interval(10, 10)[0] > 0.7
    for bad in [(1, 0), (-1, 10), (11, 10)]:
        with pytest.raises(ValueError, match="must be"):
            wilson_interval(*bad)


def test_probability_of_improvement_counts_the_pairs_one_run_wins() -> None:
    from qcsac.study.stats import improvement_probability

    # Of the 16 pairs, x beats y in 0 + 1 + 2 + 3 = 6.
    result = improvement_probability([0.1, 0.2, 0.3, 0.4], [0.15, 0.25, 0.35, 0.45])
    assert result["probability"] == pytest.approx(6 / 16) and result["runs"] == [4, 4]
    assert result["ci95"][0] <= 6 / 16 <= result["ci95"][1]
    assert result == improvement_probability([0.1, 0.2, 0.3, 0.4], [0.15, 0.25, 0.35, 0.45]), "seeded"
    assert improvement_probability([0.5, 0.5, 0.5, 0.5], [0.5, 0.5, 0.5, 0.5])["probability"] == 0.5, "ties"
    with pytest.raises(ValueError, match="at least 3 runs"):
        improvement_probability([0.1, 0.2], [0.1, 0.2, 0.3, 0.4])


def test_iqm_over_runs_trims_a_quarter_each_side() -> None:
    pytest.importorskip("rliable.library")
    # Four runs: the IQM drops the lowest and the highest and averages 0.1 and 0.2.
    est = iqm_interval([0.0, 0.1, 0.2, 1.0])
    assert est["iqm"] == pytest.approx(0.15) and est["runs"] == 4
    lo, hi = est["ci95"]
    assert 0.0 <= lo <= 0.15 <= hi <= 1.0 and hi > lo
    assert iqm_interval([0.0, 0.1, 0.2, 1.0]) == est, "seeded: the same interval every time"
    same = iqm_interval([0.3, 0.3, 0.3, 0.3])
    assert same["iqm"] == pytest.approx(0.3) and same["ci95"] == [pytest.approx(0.3)] * 2
    with pytest.raises(ValueError, match="at least 3 runs"):
        iqm_interval([0.1, 0.2])


def fake_run(
    root: Path, name: str, seed: int, precision: str, success: int, trained: int = 100, hidden: int = 64
) -> Path:
    """A run folder as train writes it, with a test score of ``success``/50."""
    run = root / name
    run.mkdir(parents=True)
    settings = {"seed": seed, "precision": precision, "hidden": hidden, "episodes": 100, "eval_every": 50}
    (run / "config.json").write_text(json.dumps({"settings": settings}))
    with (run / "metrics.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["episode", "env_steps", "wall_s"])
        for ep in range(1, 101):
            w.writerow([ep, 10 * ep, 36.0 * ep])
    (run / "eval.jsonl").write_text(
        "".join(json.dumps({"episode": ep, "success_rate": ep / 1000, "mean_return": -ep}) + "\n" for ep in (50, 100))
    )
    score = {"episodes": 50, "success": success, "success_rate": success / 50, "run_episodes": trained,
             "policy_sha256": None, "oracle": {"avoidable": 40, "success_on_avoidable": success}}  # fmt: skip
    (run / score_file_name(0, 50)).write_text(json.dumps(score))
    (run / "summary.json").write_text(json.dumps({"episodes": 100}))
    return run


def test_runs_group_by_what_differs_and_pool_their_scores(tmp_path: Path) -> None:
    fake_run(tmp_path, "a", 0, "fp32", 5)
    fake_run(tmp_path, "b", 1, "fp32", 15)
    fake_run(tmp_path, "c", 0, "bf16", 10)
    fake_run(tmp_path, "d", 1, "bf16", 20, trained=60)  # scored before it trained on: stale
    runs = load_runs(tmp_path, eval_seed=0, eval_episodes=50)
    assert [r.name for r in runs] == ["a", "b", "c", "d"] and runs[3].test is None
    groups = group_runs(runs)
    assert list(groups) == ["precision=bf16", "precision=fp32"], "hidden and seed are no factors here"
    bf16, fp32 = summarize_groups(groups)
    assert fp32.test is not None and fp32.test["success"] == 20 and fp32.test["episodes"] == 100
    assert fp32.test["ci95"] == pytest.approx(list(wilson_interval(20, 100)))
    assert fp32.among_avoidable is not None and fp32.among_avoidable["episodes"] == 80
    assert fp32.wall_h == pytest.approx(1.0) and fp32.env_steps == 1000
    # success per training hour: the mean of 10% / 1 h and 30% / 1 h
    assert fp32.success_per_hour == pytest.approx(0.2)
    assert fp32.last_held_out == pytest.approx(0.1)
    assert bf16.test is None and bf16.per_run == [0.2, None], "a group with an unscored run has no pooled score"
    assert list(group_runs(runs, ["hidden"])) == ["hidden=64"]
    with pytest.raises(ValueError, match="lr"):
        group_runs(runs, ["lr"])


def test_groups_are_ordered_by_value(tmp_path: Path) -> None:
    for width in (128, 256, 64):
        fake_run(tmp_path, f"w{width}", 0, "fp32", 5, hidden=width)
    assert list(group_runs(load_runs(tmp_path, 0, 50))) == ["hidden=64", "hidden=128", "hidden=256"]
    (three,) = summarize_groups(group_runs(load_runs(tmp_path, 0, 50), ["precision"]))
    assert three.iqm is None or three.iqm["runs"] == 3
    (run,) = (p for p in tmp_path.iterdir() if p.name == "w64")
    import shutil

    shutil.rmtree(run)
    (two,) = summarize_groups(group_runs(load_runs(tmp_path, 0, 50), ["precision"]))
    assert two.iqm is None, "two runs are too few for an interval over runs"
    pytest.importorskip("rliable.library")
    for width, seed in ((64, 2), (32, 1)):
        fake_run(tmp_path, f"w{width}", seed, "fp32", 10, hidden=width)
    (four,) = summarize_groups(group_runs(load_runs(tmp_path, 0, 50), ["precision"]))
    assert four.iqm is not None and four.iqm["iqm"] == pytest.approx(0.15) and four.iqm["runs"] == 4


def test_a_score_counts_only_for_the_weights_and_episodes_it_scored(tmp_path: Path) -> None:
    run = fake_run(tmp_path, "a", 0, "fp32", 5)
    assert load_runs(tmp_path, 0, 50)[0].test is not None
    (run / "policy.pt").write_bytes(b"retrained with --force")
    assert load_runs(tmp_path, 0, 50)[0].test is None, "other weights than the ones scored"
    (run / "policy.pt").unlink()
    with (run / "metrics.csv").open("a") as f:
        f.write("101,1010")  # a row still being written
    record = load_runs(tmp_path, 0, 50)[0]
    assert record.episodes == 100 and record.test is not None
    assert [p.episode for p in record.curve] == [50, 100]


def test_still_training_and_foreign_files_are_not_scored(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    fake_run(tmp_path, "a", 0, "fp32", 5, trained=40)  # stale score: would be scored again
    (tmp_path / "a" / "config.json").write_text(
        json.dumps({"settings": {"seed": 0, "precision": "fp32", "hidden": 64, "episodes": 200}})
    )
    assert study_main([str(tmp_path), "--evaluate", "50"]) == 0
    assert "not scoring a: still training (100 of 200 episodes)" in capsys.readouterr().err
    fake_run(tmp_path, "b", 0, "bf16", 5)
    users = tmp_path / "b" / score_file_name(0, 50)
    users.write_text(json.dumps({"episodes": 50, "success": 1}))  # a user's own evaluate --json
    assert study_main([str(tmp_path), "--evaluate", "50"]) == 2
    assert "was not written by qcsac.study" in capsys.readouterr().err
    assert json.loads(users.read_text()) == {"episodes": 50, "success": 1}, "left as it was"


@pytest.mark.slow
def test_study_scores_real_runs_and_writes_the_figure(tmp_path: Path) -> None:
    tiny = ["--hidden", "16", "--batch-size", "32", "--demo-batch-size", "32", "--learning-starts", "32",
            "--buffer-size", "2000", "--eval-every", "1", "--eval-episodes", "4", "--episodes", "2"]  # fmt: skip
    for seed in (0, 1):
        assert train_main(["--method", "sac", "--seed", str(seed), *tiny, "--out", str(tmp_path / f"s{seed}")]) == 0
    bf16 = ["--method", "sac", "--seed", "0", "--precision", "bf16", "--force-precision"]  # allowed on any CPU
    assert train_main([*bf16, *tiny, "--out", str(tmp_path / "b0")]) == 0
    figure, report = tmp_path / "fig.png", tmp_path / "study.json"
    argv = [str(tmp_path), "--evaluate", "6", "--threads", "1", "--plot", str(figure), "--json", str(report)]
    assert study_main(argv) == 0
    assert figure.stat().st_size > 10_000
    data = json.loads(report.read_text())
    assert [g["label"] for g in data["groups"]] == ["precision=bf16", "precision=fp32"]
    fp32 = data["groups"][1]
    assert fp32["seeds"] == [0, 1] and fp32["test"]["episodes"] == 12
    score = json.loads((tmp_path / "s0" / score_file_name(0, 6)).read_text())
    assert score["run_episodes"] == 2 and len(score["episode_outcomes"]) == 6
    # Scores are kept: a second study evaluates nothing and reads the same numbers.
    before = (tmp_path / "s0" / score_file_name(0, 6)).stat().st_mtime_ns
    assert study_main([str(tmp_path), "--evaluate", "6", "--json", str(report)]) == 0
    assert (tmp_path / "s0" / score_file_name(0, 6)).stat().st_mtime_ns == before
    assert json.loads(report.read_text())["groups"] == data["groups"]


def test_returns_sum_each_first_episode_to_its_last_step() -> None:
    """play_episodes' return of env k: its rewards up to and including the step that ended
    its first episode, none after the autoreset; summed here by an independent loop."""
    from qcsac.scoring import play_episodes
    from qcsac.sim import BatchSim

    def policy(obs: np.ndarray) -> np.ndarray:
        return np.tile(np.array([[-0.2, 0.3]], dtype=np.float32), (len(obs), 1))

    outcomes, returns = play_episodes(policy, 5, sim_seed=11, threads=1, benchmark="v2")
    sim = BatchSim(5, seed=11, threads=1, benchmark="v2")
    obs = sim.reset(seed=11)
    total = np.zeros(5)
    first_end: list[int | None] = [None] * 5
    for _ in range(400):
        obs, reward, _, _, info = sim.step(policy(obs))
        for k in range(5):
            if first_end[k] is None:
                total[k] += float(reward[k])
                if info["outcome"][k] != 0:
                    first_end[k] = int(info["outcome"][k])
        if all(e is not None for e in first_end):
            break
    assert [int(o) for o in outcomes] == first_end
    np.testing.assert_allclose(returns, total, rtol=1e-12)
    assert np.all(returns != 0.0)


def test_where_keeps_the_matching_runs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    fake_run(tmp_path, "a", 0, "fp32", 5)
    fake_run(tmp_path, "b", 0, "bf16", 10)
    report = tmp_path / "s.json"
    assert study_main([str(tmp_path), "--episodes", "50", "--where", "precision=bf16", "--json", str(report)]) == 0
    assert [g["runs"] for g in json.loads(report.read_text())["groups"]] == [["b"]]
    assert study_main([str(tmp_path), "--episodes", "50", "--where", "hidden=64", "--json", str(report)]) == 0
    assert [g["runs"] for g in json.loads(report.read_text())["groups"]] == [["b"], ["a"]], "bf16 before fp32"
    assert study_main([str(tmp_path), "--where", "hidden=32"]) == 2
    assert study_main([str(tmp_path), "--where", "width=32"]) == 2
    assert study_main([str(tmp_path), "--where", "hidden"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert "no run matches" in err[0] and "no run has the setting 'width'" in err[1] and "KEY=VALUE" in err[2]


def test_study_mistakes_are_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert study_main([str(tmp_path / "nowhere")]) == 2
    assert study_main([str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "is not a folder" in err[0] and "holds no run folders" in err[1]


def study_run(root: Path, method: str, seed: int, success: int, **settings: object) -> Path:
    """A finished run folder of a configuration with training rows and a test score of ``success``/50."""
    run = root / f"{method}-{settings.get('ablation', '')}-{settings.get('sddu', '')}-s{seed}"
    run.mkdir(parents=True)
    full = {"method": method, "seed": seed, "episodes": 100, "hidden": 128, **settings}
    (run / "config.json").write_text(json.dumps({"settings": full}))
    with (run / "metrics.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["episode", "env_steps", "return", "demo_episodes", "wall_s"])
        for ep in range(1, 101):
            w.writerow([ep, 10 * ep, -40 + ep * (seed + 1) / 10, 200 + ep // 10, 36.0 * ep])
    (run / "eval.jsonl").write_text(
        "".join(json.dumps({"episode": ep, "success_rate": ep / 1000}) + "\n" for ep in (50, 100))
    )
    failures = {o: {"avoidable": 1, "not_found": 2} for o in ("collision", "offroad", "spin", "stalled", "timeout")}
    oracle = {"avoidable": 40, "success_on_avoidable": success, "success_among_avoidable": success / 40,
              "success_on_not_found": 0, "failures": failures}  # fmt: skip
    # Seed s succeeds in scenarios s, s + 1, …: the runs of a configuration overlap.
    outcomes = ["success" if seed <= k < seed + success else "collision" for k in range(50)]
    score = {"episodes": 50, "success": success, "success_rate": success / 50, "run_episodes": 100,
             "policy_sha256": None, "oracle": oracle, "episode_outcomes": outcomes}  # fmt: skip
    (run / score_file_name(0, 50)).write_text(json.dumps(score))
    (run / "summary.json").write_text(json.dumps({"episodes": 100}))
    return run


@pytest.mark.slow
def test_the_report_is_table_one_and_fig_7_the_same_every_time(tmp_path: Path) -> None:
    root = tmp_path / "runs"
    for seed, success in enumerate((10, 20, 30, 40, 45)):
        study_run(root, "qcsac", seed, success, ablation="full")
        study_run(root, "sac", seed, success // 5)
    for seed in range(3):
        study_run(root, "qcsac", seed, 5, ablation="no-sddu")
        study_run(root, "bc", seed, 0, sddu=True)
    first, second = tmp_path / "r1", tmp_path / "r2"
    assert study_main([str(root), "--episodes", "50", "--report", str(first)]) == 0
    assert study_main([str(root), "--episodes", "50", "--report", str(second)]) == 0
    names = sorted(p.name for p in first.iterdir())
    assert names == ["fig7a.png", "fig7b.png", "fig7c.png", "report.json", "table1.md"]
    for name in names:
        assert (first / name).read_bytes() == (second / name).read_bytes(), name
    table = (first / "table1.md").read_text().splitlines()
    qcsac = next(line for line in table if line.startswith("| QC-SAC |"))
    assert "| 81.8% |" in qcsac and "| 20.0% 40.0% 60.0% 80.0% 90.0% |" in qcsac and "| 58.0% |" in qcsac
    assert "1.0 / 2.0" in qcsac and "[" in qcsac, "IQM with its interval over five runs"
    assert next(line for line in table if line.startswith("| QC-SAC w/o SDDU |")).count("[") == 1, "three runs"
    assert any(line.startswith("| BC + SDDU |") for line in table)
    report = json.loads((first / "report.json").read_text())
    rows = {c["name"]: c for c in report["configurations"]}
    assert rows["QC-SAC"]["iqm"]["runs"] == 5 and rows["SAC"]["paper"] == 0.19
    assert list(rows) == ["QC-SAC", "SAC", "BC + SDDU", "QC-SAC w/o SDDU"]
    assert (first / "fig7a.png").stat().st_size > 30_000
    # Seed s of QC-SAC succeeds in scenarios s … s + 9 up to 4 … 48: together 0-48.
    # SAC's in s … s + 1 up to 4 … 12: 0-12; BC + SDDU's in none; QC-SAC w/o SDDU's in 0-6.
    assert rows["QC-SAC"]["solved"] == list(range(49)) and len(rows["SAC"]["solved"]) == 13
    assert "Test scenarios solved by at least one seed: QC-SAC 49, SAC 13, BC + SDDU 0, QC-SAC w/o SDDU 7" in "".join(
        table
    )
    assert "by at least one run of these: 49." in "".join(table)
    assert "no way through: 0 in 16 runs (no run beats the oracle)." in "".join(table)
    # Every QC-SAC run beats every SAC run and every run without SDDU; BC + SDDU has no BC to face.
    assert "QC-SAC over SAC 1.00 [1.00, 1.00]; QC-SAC over QC-SAC w/o SDDU 1.00 [1.00, 1.00]." in "".join(table)
    assert [(p["better"], p["than"]) for p in report["improvement"]] == [
        ("QC-SAC", "SAC"),
        ("QC-SAC", "QC-SAC w/o SDDU"),
    ]
    # Paired over the 50 scenarios: QC-SAC's mean 58% against SAC's 11.6%, the same pairs.
    paired = {(p["better"], p["than"]): p for p in report["paired_over_scenarios"]}
    assert list(paired) == [("QC-SAC", "SAC"), ("QC-SAC", "QC-SAC w/o SDDU")]
    assert paired["QC-SAC", "SAC"]["difference"] == pytest.approx(0.58 - 0.116)
    assert "QC-SAC − SAC +46.4 [" in "".join(table)
    assert report["late_slope"] == [], "runs of 100 episodes never reach episode 2,000"


def test_the_report_refuses_runs_of_different_studies(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    study_run(tmp_path, "qcsac", 0, 10, ablation="full")
    study_run(tmp_path, "sac", 0, 10, hidden=256)
    assert study_main([str(tmp_path), "--episodes", "50", "--report", str(tmp_path / "r")]) == 2
    assert "differs from the study's other runs in hidden" in capsys.readouterr().err
