"""``python -m qcsac.sweep`` (docs/sweeps.md): a grid or a file of argument sets becomes named
runs; a real sweep of tiny runs finishes them, skips them on a rerun, resumes them when
their target grows, reports a broken run while the other finishes, and the Ray backend on
a real local Ray gives the local backend's results exactly (runs are deterministic given
their seed); a mistake in the command is one line and exit status 2 with nothing run."""

from __future__ import annotations

import dataclasses
import json
import shlex
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from helpers import run_metrics
from qcsac import run_folder
from qcsac.learn.flags import SWITCHES
from qcsac.learn.settings import TrainSettings
from qcsac.sweep import grid, rundir
from qcsac.sweep.__main__ import main as sweep_main
from qcsac.sweep.progress import ProgressView
from qcsac.sweep.runner import RunResult
from qcsac.train import build_parser as train_parser

TINY = [
    "episodes=2", "hidden=16", "batch_size=32", "demo_batch_size=32", "learning_starts=32",
    "buffer_size=2000", "eval_every=2", "eval_episodes=2",
]  # fmt: skip
ROOT = Path(__file__).resolve().parents[1]
GRID = ["--methods", "sac", "--seeds", "0", "1"]
S0, S1 = (s.name for s in grid.expand_grid(["sac"], ["full"], [0, 1], grid.parse_assignments(TINY), Path()))
"""The grid's run names (``sac-s0-`` and a digest of the tiny settings)."""


def sweep(root: Path, *args: str, tiny: list[str] = TINY, summary: Path | None = None) -> tuple[int, dict[str, Any]]:
    """Runs a sweep in this process (each run is a train child); its exit status and --json summary."""
    summary = summary or root.parent / f"{root.name}.json"
    status = sweep_main(["--root", str(root), "--json", str(summary), "--progress-every", "0", *args, "--set", *tiny])
    return status, json.loads(summary.read_text())


def by_name(summary: dict[str, Any]) -> dict[str, dict[str, Any]]:
    return {r["name"]: r for r in summary["runs"]}


@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, int, dict[str, Any]]:
    root = tmp_path_factory.mktemp("local") / "sweep"
    status, summary = sweep(root, *GRID, "--workers", "2")
    return root, status, summary


# Runs and their names -------------------------------------------------------------------


def test_grid_is_methods_by_ablations_by_seeds_with_ablations_for_qcsac_only(tmp_path: Path) -> None:
    v2 = {"benchmark": "v2"}
    specs = grid.expand_grid(["qcsac", "sac"], ["full", "none"], [0, 1], v2, tmp_path)
    assert [s.name for s in specs] == [
        "qcsac-full-s0", "qcsac-full-s1", "qcsac-none-s0", "qcsac-none-s1", "sac-s0", "sac-s1",
    ]  # fmt: skip
    assert specs[2].args == {"method": "qcsac", "ablation": "none", "seed": 0, **v2}
    assert specs[4].args == {"method": "sac", "seed": 0, **v2}
    assert all(s.out == tmp_path / s.name for s in specs)
    # v2 runs keep the names they had before versions were named; a v3 run, the default,
    # never takes one of them.
    v3 = grid.expand_grid(["sac"], ["full"], [0], {}, tmp_path)[0]
    assert v3.name.startswith("sac-s0-") and v3.name == grid.run_name({"method": "sac", "benchmark": "v3"})


def test_other_settings_add_a_digest_that_ignores_resumable_ones(tmp_path: Path) -> None:
    v2 = {"benchmark": "v2"}
    plain = grid.expand_grid(["sac"], ["full"], [0], {"episodes": 20, "eval_every": 5, **v2}, tmp_path)[0]
    wide = grid.expand_grid(["sac"], ["full"], [0], {"hidden": 32, **v2}, tmp_path)[0]
    wider = grid.expand_grid(["sac"], ["full"], [0], {"hidden": 64, "episodes": 9, **v2}, tmp_path)[0]
    assert plain.name == "sac-s0", "episodes and eval_every may change on resume, so they keep the run's name"
    assert wide.name.startswith("sac-s0-") and len(wide.name) == len("sac-s0-") + 6
    assert wide.name != wider.name
    assert wide.name == grid.run_name({"hidden": 32, "seed": 0, "method": "sac", **v2}), "the digest ignores key order"


EVERY_SETTING: dict[str, Any] = {
    "method": "qcsac", "ablation": "no-sddu", "qnfd": True, "sddu": False, "fer": False, "seed": 3,
    "episodes": 7, "num_envs": 2, "device": "cuda", "precision": "bf16", "hidden": 32, "gamma": 0.95,
    "tau": 0.01, "lr": 1e-3, "batch_size": 32, "demo_batch_size": 16, "buffer_size": 1000,
    "learning_starts": 64, "target_entropy": -1.5, "initial_alpha": 0.5, "bc_lambda": 0.2,
    "bc_action_clip": 0.99, "fer_scale": 0.25, "demos": "d.npz", "demo_capacity": 10, "eval_every": 5,
    "eval_episodes": 3, "checkpoint_every": 4, "status_every": 2, "config": {"road": {"friction": 1.0}},
    "log_std_bound": "clip", "squash_correction": "epsilon", "update_path": "eager", "demo_term_scale": 2.0,
    "grad_norms": True, "benchmark": "v2",
}  # fmt: skip
"""A value other than the default for every setting (the method apart: an ablation is QC-SAC's;
the update path apart: the fast paths compute in fp32, and the precision here is bf16)."""


def test_train_flags_give_train_the_same_settings(tmp_path: Path) -> None:
    # Every setting the sweep writes, train's parser reads back to the same value and type,
    # and the sweep's own --set reads the same text to the same value.
    assert set(EVERY_SETTING) == {f.name for f in dataclasses.fields(TrainSettings)}
    assert all(v != getattr(TrainSettings(), k) for k, v in EVERY_SETTING.items() if k not in ("method", "update_path"))
    spec = grid.specs_from([EVERY_SETTING], tmp_path)[0]
    flags = spec.train_flags()
    parsed = vars(train_parser().parse_args(flags))
    parsed.pop("threads"), parsed.pop("force_precision"), parsed.pop("force"), parsed.pop("debug")
    assert {k: v for k, v in parsed.items() if v is not None} == EVERY_SETTING
    assert all(type(parsed[k]) is type(v) for k, v in EVERY_SETTING.items())
    texts = [f"{flags[i][2:]}={flags[i + 1]}" for i in range(len(flags) - 1) if not flags[i + 1].startswith("--")]
    assert grid.parse_assignments(texts) == {k: v for k, v in EVERY_SETTING.items() if k not in SWITCHES}


def test_the_committed_study_keeps_its_run_names_and_settings() -> None:
    # results/study-v2's command (its README): the sweep names the committed run folders,
    # and the train command it starts for each gives the settings that run recorded.
    study = ROOT / "results" / "study-v2"
    extra = grid.parse_assignments(
        ["benchmark=v2", "hidden=128", "precision=fp32", "episodes=3000", "eval_every=50", "eval_episodes=100"]
    )
    specs = {s.name: s for s in grid.read_file(study / "runs.json", extra, study / "runs")}
    committed = sorted(p.name for p in (study / "runs").iterdir() if (p / "config.json").exists())
    assert len(committed) > 10 and set(committed) <= set(specs)
    for name in committed:
        parsed = vars(train_parser().parse_args(specs[name].train_flags()))
        given = {k: v for k, v in parsed.items() if k in EVERY_SETTING}
        recorded = json.loads((study / "runs" / name / "config.json").read_text())["settings"]
        assert TrainSettings(**given) == TrainSettings.from_dict(recorded), name


def test_set_values_are_typed_like_train_options() -> None:
    got = grid.parse_assignments(["episodes=20", "lr=1e-3", "fer=false", "demos=d.npz", 'config={"road": {}}'])
    assert got == {"episodes": 20, "lr": 1e-3, "fer": False, "demos": "d.npz", "config": {"road": {}}}


def test_json_and_toml_files_list_argument_sets_and_set_overrides_them(tmp_path: Path) -> None:
    sets = [{"method": "sac", "seed": 0, "episodes": 5}, {"method": "qcsac", "ablation": "none", "name": "mine"}]
    (tmp_path / "runs.json").write_text(json.dumps({"run": sets}))
    (tmp_path / "runs.toml").write_text(
        '[[run]]\nmethod = "sac"\nseed = 0\nepisodes = 5\n\n'
        '[[run]]\nmethod = "qcsac"\nablation = "none"\nname = "mine"\n'
    )
    for name in ("runs.json", "runs.toml"):
        specs = grid.read_file(tmp_path / name, {"episodes": 7, "benchmark": "v2"}, tmp_path / "root")
        assert [s.name for s in specs] == ["sac-s0", "mine"]
        assert specs[0].args == {"method": "sac", "seed": 0, "episodes": 7, "benchmark": "v2"}
        assert specs[1].target_episodes == 7


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--set", "hiden=32"], ["'hiden'", "not a training setting"]),
        (["--set", "hidden=wide"], ["hidden", "int"]),
        (["--set", "gamma=1.5"], ["gamma must be in (0, 1)"]),
        (["--set", "device=gpu"], ["device", "cpu, cuda"]),
        (["--set", "out=x"], ["out", "ROOT/NAME"]),
        (["--set", "seed=3"], ["--seeds"]),
        (["--methods", "sac", "--ablations", "none", "--set", "qnfd=maybe"], ["true or false"]),
        (["--methods", "dqn"], ["invalid choice"]),
        (["--address", "auto"], ["--backend ray"]),
        (["--file", "{tmp}/runs.json", "--seeds", "1"], ["--file"]),
        (["--file", "{tmp}/dup.json", "--set", "benchmark=v2"], ["'sac-s0' is also #1"]),
        (["--file", "{tmp}/typed.json"], ["hidden = 32.0", "wrong type"]),
        (["--file", "{tmp}/bad.json"], ["not JSON"]),
        (["--file", "{tmp}/missing.json"], ["missing.json"]),
        (["--workers", "0"], ["--workers"]),
        (["--seeds", "1", "-1"], ["seed must be an integer in [0, 2**64), got -1"]),
    ],
)
def test_mistakes_are_one_line_and_run_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], words: list[str]
) -> None:
    (tmp_path / "runs.json").write_text(json.dumps([{"method": "sac"}]))
    (tmp_path / "dup.json").write_text(json.dumps([{"method": "sac"}, {"method": "sac", "episodes": 9}]))
    (tmp_path / "typed.json").write_text(json.dumps([{"method": "sac", "hidden": 32.0}]))
    (tmp_path / "bad.json").write_text("[{")
    root = tmp_path / "root"
    status = sweep_main(["--root", str(root), *(a.replace("{tmp}", str(tmp_path)) for a in args)])
    err = capsys.readouterr().err
    assert status == 2
    assert err.count("\n") == 1 and err.startswith("python -m qcsac.sweep: error: "), err
    for word in words:
        assert word in err
    assert not root.exists()


def test_dry_run_lists_states_and_commands(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    v2 = ["--set", "benchmark=v2"]
    assert sweep_main(["--root", str(tmp_path), "--methods", "sac", "--seeds", "4", "--dry-run", *v2]) == 0
    line = capsys.readouterr().out.strip()
    assert line.startswith("sac-s4  new  ") and f"--out {tmp_path / 'sac-s4'} --force" in line
    assert "--benchmark v2" in line
    assert not (tmp_path / "sac-s4").exists()


def test_threads_are_each_runs_torch_threads(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # --threads K reaches train as its own --threads K (train's default 1 goes unsaid).
    assert sweep_main(["--root", str(tmp_path), "--methods", "sac", "--threads", "3", "--dry-run"]) == 0
    line = capsys.readouterr().out.split("  ", 2)[2]
    assert vars(train_parser().parse_args(shlex.split(line)[3:]))["threads"] == 3
    assert sweep_main(["--root", str(tmp_path), "--methods", "sac", "--dry-run"]) == 0
    assert "--threads" not in capsys.readouterr().out


# Run folders and the progress view ------------------------------------------------------


def test_a_folders_state_decides_how_its_run_starts(tmp_path: Path) -> None:
    assert run_folder.PREVIOUS_CHECKPOINT in run_folder.TRAINED_FILES and run_folder.SUMMARY in run_folder.TRAINED_FILES
    assert rundir.begin_state(tmp_path, 5) == "new"
    (tmp_path / "metrics.csv").write_text("episode\n1\n")
    assert rundir.begin_state(tmp_path, 5) == "new", "killed before its first checkpoint: starts over"
    (tmp_path / run_folder.CHECKPOINT).write_bytes(b"")
    assert rundir.begin_state(tmp_path, 5) == "unfinished"
    (tmp_path / run_folder.SUMMARY).write_text(json.dumps({"episodes": 5}))
    assert rundir.begin_state(tmp_path, 5) == "finished"
    assert rundir.begin_state(tmp_path, 6) == "unfinished", "a raised target resumes the run"


def test_metrics_reader_follows_appends_and_rewrites(tmp_path: Path) -> None:
    path = tmp_path / "metrics.csv"
    reader = run_folder.MetricsFollower(tmp_path)
    assert reader.read().episodes == 0
    path.write_text("episode,env_steps,wall_s\n1,10,0.5\n2,25,1.0\n3,3")
    progress = reader.read()
    assert (progress.episodes, progress.env_steps, progress.steps_per_s) == (2, 25, 25.0), "a partial line waits"
    with path.open("a") as f:
        f.write("0,2.0\n")
    assert (reader.read().episodes, reader.read().env_steps) == (3, 30)
    tmp = tmp_path / "new.csv"
    tmp.write_text("episode,env_steps,wall_s\n1,10,0.5\n")
    tmp.replace(path)
    assert reader.read().episodes == 1, "a resume rewrites the file up to its checkpoint"


# A real sweep ---------------------------------------------------------------------------


@pytest.mark.slow
def test_local_sweep_finishes_every_run(local_sweep: tuple[Path, int, dict[str, Any]]) -> None:
    root, status, summary = local_sweep
    assert status == 0
    runs = by_name(summary)
    assert set(runs) == {S0, S1} and S0.startswith("sac-s0-")
    for name, run in runs.items():
        assert (run["began_as"], run["state"], run["exit_code"]) == ("new", "finished", 0)
        assert run["dir"] == str(root / name) and run["args"]["seed"] == (name == S1)
        assert run["episodes"] == run["target_episodes"] == 2 and run["wall_s"] > 0
        assert (run["held_out"]["episode"], run["held_out"]["scenarios"]) == (2, 2)
        assert len(run_metrics(root / name)) == 2
        assert "new run:" in (root / name / run_folder.LOG).read_text()
    assert summary["totals"] | {"wall_s": 0} == {
        "runs": 2, "finished": 2, "broken": 0, "interrupted": 0, "pending": 0, "skipped": 0, "episodes": 4, "wall_s": 0,
    }  # fmt: skip
    assert run_metrics(root / S0) != run_metrics(root / S1), "the seed reaches the run"


def test_rerun_skips_finished_runs(local_sweep: tuple[Path, int, dict[str, Any]], tmp_path: Path) -> None:
    root, _, _ = local_sweep
    logs = {p: p.read_text() for p in root.glob(f"*/{run_folder.LOG}")}
    status, summary = sweep(root, *GRID, summary=tmp_path / "rerun.json")
    assert status == 0
    assert {(r["began_as"], r["state"], r["exit_code"]) for r in summary["runs"]} == {("finished", "finished", None)}
    assert summary["totals"]["skipped"] == 2
    assert {p: p.read_text() for p in root.glob(f"*/{run_folder.LOG}")} == logs, "no train was started"


@pytest.mark.slow
def test_raising_the_target_resumes_runs_from_their_checkpoints(
    local_sweep: tuple[Path, int, dict[str, Any]], tmp_path: Path
) -> None:
    root = tmp_path / "sweep"
    shutil.copytree(local_sweep[0] / S0, root / S0)
    before = run_metrics(root / S0)
    status, summary = sweep(root, "--methods", "sac", tiny=[*TINY, "episodes=3"])
    assert status == 0
    (run,) = summary["runs"]
    assert (run["name"], run["began_as"], run["state"], run["episodes"]) == (S0, "unfinished", "finished", 3)
    assert run_metrics(root / S0)[:2] == before
    assert f"--resume {root / S0}" in (root / S0 / run_folder.LOG).read_text()
    assert [r["episode"] for r in json.loads((root / S0 / "config.json").read_text())["resumes"]] == [2]


@pytest.mark.slow
def test_a_broken_run_is_reported_while_the_other_finishes(tmp_path: Path) -> None:
    (tmp_path / "runs.toml").write_text(
        '[[run]]\nmethod = "sac"\nseed = 2\nname = "sac-ok"\n\n'
        f'[[run]]\nmethod = "bc"\nname = "bc-lost-demos"\ndemos = "{tmp_path / "nowhere.npz"}"\n'
    )
    status, summary = sweep(tmp_path / "sweep", "--file", str(tmp_path / "runs.toml"), "--workers", "2")
    assert status == 1
    runs = by_name(summary)
    assert (runs["sac-ok"]["state"], runs["sac-ok"]["episodes"]) == ("finished", 2)
    broken = runs["bc-lost-demos"]
    assert (broken["state"], broken["exit_code"]) == ("broken", 2)
    assert any("nowhere.npz" in line for line in broken["error"]), broken["error"]
    assert summary["totals"]["broken"] == 1 and summary["totals"]["finished"] == 1


@pytest.mark.slow
def test_an_interrupted_sweep_checkpoints_its_runs_and_the_next_resumes_them(tmp_path: Path) -> None:
    root = tmp_path / "sweep"
    argv = ["--root", str(root), "--methods", "sac", "--json", str(tmp_path / "stopped.json"), "--progress-every", "0"]
    long = [*TINY, "episodes=100000", "checkpoint_every=100000", "eval_every=0"]
    # A test run started in the background by a script ignores SIGINT, and children inherit
    # that; the sweep is started as a terminal's foreground job would be.
    sweep_process = subprocess.Popen(
        [sys.executable, "-m", "qcsac.sweep", *argv, "--set", *long],
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    (spec,) = grid.expand_grid(["sac"], ["full"], [0], grid.parse_assignments(long), root)
    try:
        deadline = time.monotonic() + 120
        while run_folder.MetricsFollower(spec.out).read().episodes < 1 and time.monotonic() < deadline:
            time.sleep(0.2)
        sweep_process.send_signal(signal.SIGINT)  # Ctrl-C reaches the sweep only: its children have their own sessions
        assert sweep_process.wait(timeout=120) == 130
    finally:
        # A failed wait must not leave the sweep and its training child running after the test.
        if sweep_process.poll() is None:
            sweep_process.terminate()
            try:
                sweep_process.wait(timeout=60)
            except subprocess.TimeoutExpired:
                sweep_process.kill()
    (stopped,) = json.loads((tmp_path / "stopped.json").read_text())["runs"]
    assert (stopped["state"], stopped["exit_code"]) == (
        "interrupted",
        128 + signal.SIGTERM,
    )  # the sweep stops it with SIGTERM
    assert rundir.begin_state(spec.out, spec.target_episodes) == "unfinished"
    done = len(run_metrics(spec.out))
    assert done >= 1, "train checkpointed where it stopped (checkpoint_every is never reached)"
    before = run_metrics(spec.out)
    status, summary = sweep(root, "--methods", "sac", tiny=[*long, f"episodes={done + 1}"])
    assert status == 0
    assert (summary["runs"][0]["began_as"], summary["runs"][0]["episodes"]) == ("unfinished", done + 1)
    assert run_metrics(spec.out)[:done] == before


def test_progress_view_has_a_line_per_run_and_totals(local_sweep: tuple[Path, int, dict[str, Any]]) -> None:
    root, _, _ = local_sweep
    specs = grid.expand_grid(["sac"], ["full"], [0, 1], grid.parse_assignments(TINY), root)
    view = ProgressView(specs, every_s=0)
    view.record(RunResult(S0, "new", "finished", 0, 1.0))
    line = view.run_line(specs[0])
    assert line.split()[:3] == [S0, "finished", "2/2"] and "steps/s" in line and "held-out" in line
    assert view.state(specs[1]) == "queued", "its log predates the view"
    assert ": 2 runs: 1 finished, 0 running, 1 queued | episodes 4/4 | " in view.totals_line()
    broken = RunResult("sac-s1", "new", "broken", 2, 1.0, ["error: no such file"])
    assert view.result_line(broken) == "sac-s1: broken (exit 2, 1 s)\n    error: no such file"


# The Ray backend ------------------------------------------------------------------------


@pytest.mark.slow
def test_ray_backend_gives_the_local_backends_results(
    local_sweep: tuple[Path, int, dict[str, Any]], tmp_path: Path
) -> None:
    pytest.importorskip("ray")
    local_root, _, local_summary = local_sweep
    root = tmp_path / "sweep"
    status, summary = sweep(root, *GRID, "--backend", "ray", "--workers", "2")
    assert status == 0 and summary["backend"] == "ray"
    for name, run in by_name(summary).items():
        assert (run["state"], run["episodes"]) == ("finished", 2)
        assert run_metrics(root / name) == run_metrics(local_root / name), (
            f"{name}: metrics.csv differs from the local run"
        )
        assert (root / name / "eval.jsonl").read_text() == (local_root / name / "eval.jsonl").read_text()
        assert (root / name / "policy.pt").read_bytes() == (local_root / name / "policy.pt").read_bytes()
        assert run["held_out"] == by_name(local_summary)[name]["held_out"]


@pytest.mark.slow
def test_a_finished_run_without_its_checkpoints_is_never_retrained(tmp_path: Path) -> None:
    # A finished run whose checkpoints were deleted (they are large) and whose target is
    # raised cannot be extended; the sweep leaves it as it is and says why, never --force.
    root = tmp_path / "sweep"
    status, _ = sweep(root, "--methods", "sac")
    assert status == 0
    (out,) = [p for p in root.iterdir() if p.is_dir()]
    for name in (run_folder.CHECKPOINT, run_folder.PREVIOUS_CHECKPOINT):
        (out / name).unlink(missing_ok=True)
    kept = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    assert rundir.begin_state(out, 3) == "stranded"
    status, summary = sweep(root, "--methods", "sac", tiny=[*TINY, "episodes=3"])
    (run,) = summary["runs"]
    assert status == 1 and run["state"] == "broken" and run["began_as"] == "stranded"
    assert "without its checkpoint" in " ".join(run["error"])
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file() and p.name != run_folder.LOG} == {
        k: v for k, v in kept.items() if k != run_folder.LOG
    }
