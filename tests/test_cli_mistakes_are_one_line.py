"""A user's mistake on the command line is one line on stderr and exit status 2, with nothing
written to disk; ``--debug`` shows the traceback as well; Ctrl-C is one line and 130."""

from __future__ import annotations

import importlib
import json
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from qcsac import _cli, demos, render
from qcsac.demos import __main__ as demos_cli
from qcsac.extras import MissingExtraError


def one_line_error(capsys: pytest.CaptureFixture[str], status: int | None, prog: str, *words: str) -> None:
    err = capsys.readouterr().err
    assert status == 2
    assert err.count("\n") == 1 and err.startswith(f"{prog}: error: "), err
    for word in words:
        assert word in err


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--config", '{"road": {"frction": 1.0}}'], ["road.frction"]),
        (["--config", "{road"], ["not JSON"]),
        (["--policy", "runs/nowhere"], ["runs/nowhere", "no such file"]),
        (["--out", "{tmp}/x.avi"], [".gif or .mp4"]),
        (["--scenario", '{"ego_lane": 9}'], ["ego_lane"]),
        (["--episodes", "0", "--out-dir", "{tmp}/v"], ["--episodes"]),
        (["--episodes", "3", "--out", "{tmp}/x.gif"], ["--episodes 3", "--out-dir"]),
    ],
)
def test_render_mistakes(tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], words: list[str]) -> None:
    argv = [a.replace("{tmp}", str(tmp_path)) for a in args]
    if "--out" not in argv and "--out-dir" not in argv:
        argv += ["--out", str(tmp_path / "out" / "e.gif")]
    status = exit_status(lambda: render.main(argv))
    one_line_error(capsys, status, render.PROG, *words)
    assert list(tmp_path.iterdir()) == []


def exit_status(call: Callable[[], int]) -> int | None:
    try:
        return call()
    except SystemExit as stop:
        return stop.code if isinstance(stop.code, int) else None


def test_missing_optional_package(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def missing(module: str, extra: str, purpose: str) -> None:
        raise MissingExtraError(f"{purpose} needs {module}: pip install 'qcsac[{extra}]'")

    monkeypatch.setattr("qcsac.recording.require", missing)
    status = render.main(["--out", str(tmp_path / "e.mp4")])
    one_line_error(capsys, status, render.PROG, "qcsac[video]")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--set", "bravery=1"], ["unknown demonstrator settings"]),
        (["--set", "gain_bias"], ["NAME=VALUE"]),
        (["--config", '{"road": {"lanes": 1}}'], ["road.lanes"]),
        (["--out", "{tmp}/d.txt"], [".npz"]),
        (["--episodes", "0"], ["--episodes must be at least 1, got 0"]),
    ],
)
def test_demos_mistakes(tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], words: list[str]) -> None:
    argv = ["--episodes", "1", *(a.replace("{tmp}", str(tmp_path)) for a in args)]
    if "--out" not in argv:
        argv += ["--out", str(tmp_path / "sub" / "d.npz")]
    status = exit_status(lambda: demos_cli.main(argv))
    one_line_error(capsys, status, demos_cli.PROG, *words)
    assert list(tmp_path.iterdir()) == []


def test_demos_out_onto_an_existing_file_refuses_unless_forced(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "d.npz"
    out.write_bytes(b"a user's file")
    status = exit_status(lambda: demos_cli.main(["--episodes", "1", "--out", str(out), "--num-envs", "1"]))
    one_line_error(capsys, status, demos_cli.PROG, f"--out {out} exists", "--force")
    assert out.read_bytes() == b"a user's file"
    assert demos_cli.main(["--episodes", "1", "--out", str(out), "--num-envs", "1", "--force"]) == 0
    assert demos.load(out).num_episodes == 1


def test_broken_or_missing_policy_files_are_one_short_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from qcsac import evaluate
    from qcsac.learn import checkpoint

    run = tmp_path / "run"
    checkpoint.save_atomic(run / "policy.pt", {"format": 2, "actor": {}})
    (run / "policy.pt").write_bytes((run / "policy.pt").read_bytes()[:300])  # a torn copy
    status = evaluate.main([str(run), "--episodes", "1", "--no-oracle"])
    one_line_error(capsys, status, "python -m qcsac.evaluate", f"{run / 'policy.pt'} is truncated or corrupt")
    (run / "policy.pt").rename(run / "checkpoint.pt")
    status = evaluate.main([str(run), "--episodes", "1", "--no-oracle"])
    one_line_error(
        capsys, status, "python -m qcsac.evaluate", f"no policy at {run / 'policy.pt'}", str(run / "checkpoint.pt")
    )


def test_interrupt_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    def interrupted(argv: list[str] | None) -> int:
        raise KeyboardInterrupt

    assert _cli.run(interrupted, [], "prog") == 130
    assert capsys.readouterr().err == "prog: interrupted\n"


def test_debug_shows_the_traceback(capsys: pytest.CaptureFixture[str]) -> None:
    def broken(argv: list[str] | None) -> int:
        raise ValueError("bad")

    assert _cli.run(broken, ["x"], "prog") == 2
    assert "Traceback" not in capsys.readouterr().err
    assert _cli.run(broken, ["--debug"], "prog") == 2
    err = capsys.readouterr().err
    assert "Traceback" in err and err.endswith("prog: error: bad\n")


def test_module_run_prints_no_traceback(tmp_path: Path) -> None:
    command = [
        sys.executable,
        "-m",
        "qcsac.render",
        "--config",
        '{"road": {"frction": 1}}',
        "--out",
        str(tmp_path / "e.gif"),
    ]
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "road.frction" in done.stderr and "Traceback" not in done.stderr
    debug = subprocess.run([*command, "--debug"], capture_output=True, text=True, check=False)
    assert "Traceback" in debug.stderr


# Every command -------------------------------------------------------------------------

COMMANDS = {
    "qcsac.train": ["--threads", "0"],
    "qcsac.evaluate": ["nowhere", "--episodes", "0"],
    "qcsac.render": ["--out-dir", "{tmp}/v", "--episodes", "0"],
    "qcsac.rollout": ["--episodes", "0"],
    "qcsac.drive": ["--record", "{tmp}/d.npz", "--seed", "many"],
    "qcsac.demos.__main__": ["--out", "{tmp}/d.npz", "--episodes", "-1"],
    "qcsac.bench.simulator": ["--seconds", "0"],
    "qcsac.bench.learner": ["--rounds", "0"],
    "qcsac.bench.footprint": ["--episode-length", "0"],
    "qcsac.bench.sb3_sac": ["--out", "{tmp}/sb3", "--episodes", "0"],
    "qcsac.oracle.__main__": ["--episodes", "0"],
    "qcsac.oracle.audit": ["--scenarios", "0"],
    "qcsac.study.__main__": ["{tmp}", "--threads", "0"],
    "qcsac.sweep.__main__": ["--root", "{tmp}/sweep", "--workers", "0"],
}
"""Each command's module and a command line ending in a bad value of one of its flags."""


def test_every_console_script_is_a_modules_main() -> None:
    tomllib = pytest.importorskip("tomllib")
    pyproject = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())
    targets = set(pyproject["project"]["scripts"].values())
    assert {t.partition(":")[2] for t in targets} == {"main"}
    assert {t.partition(":")[0] for t in targets} <= set(COMMANDS)


@pytest.mark.parametrize("module", sorted(COMMANDS))
def test_every_commands_main_returns_2_with_one_line_for_a_bad_flag_value(
    module: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    if module == "qcsac.drive":
        pytest.importorskip("pygame")
    if module in ("qcsac.bench.learner", "qcsac.bench.footprint", "qcsac.bench.sb3_sac"):
        pytest.importorskip("torch")
    command = importlib.import_module(module)
    argv = [a.replace("{tmp}", str(tmp_path)) for a in COMMANDS[module]]
    status = command.main(argv)
    err = capsys.readouterr().err
    assert status == 2
    assert err.count("\n") == 1 and ": error: " in err and argv[-2] in err, err
    assert command.main(["--help"]) == 0
    assert list(tmp_path.iterdir()) == []


EVAL_SEED_COMMANDS = ["qcsac.evaluate", "qcsac.oracle.__main__", "qcsac.oracle.audit", "qcsac.oracle.adversary",
                      "qcsac.study.__main__", "qcsac.study.compare", "qcsac.study.margin", "qcsac.render"]  # fmt: skip


@pytest.mark.parametrize("module", EVAL_SEED_COMMANDS)
def test_the_evaluation_seed_is_seed_everywhere(module: str, capsys: pytest.CaptureFixture[str]) -> None:
    """SPEC §9's ``qcsac.evaluate CHECKPOINT --episodes 500 --seed S``: every command that
    picks evaluate's test set spells it the same way, and no other way."""
    command = importlib.import_module(module)
    assert command.main(["--help"]) == 0
    text = capsys.readouterr().out
    assert "--seed" in text and "--eval-seed" not in text
    assert "evaluation seed" in " ".join(text.split())


def test_render_shows_the_test_episodes_evaluate_scores(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from qcsac.scoring import evaluation_scenarios

    out, summary = str(tmp_path / "t.gif"), tmp_path / "t.json"
    args = ["--policy", "zero", "--out", out, "--json", str(summary)]
    assert render.main([*args, "--seed", "1", "--test-episode", "2"]) == 0
    shown = json.loads(summary.read_text())
    assert shown["seed"] == 1 and shown["test_episode"] == 2
    assert shown["scenario"] == json.loads(json.dumps(evaluation_scenarios(3, 1, threads=1)[-1]))
    assert render.main(args) == 0  # defaults: evaluation seed 0, test episode 0
    assert json.loads(summary.read_text())["scenario"] == json.loads(json.dumps(evaluation_scenarios(1, 0)[0]))
    capsys.readouterr()
    assert render.main([*args, "--scenario", '{"kick_impulse": 0}', "--test-episode", "3"]) == 2
    assert "--scenario pins a scenario of your own" in capsys.readouterr().err


# Sizes are checked before they are allocated: a count or a width this machine cannot hold is
# one line naming the option and what it would take, never an allocator abort or the OOM killer.
HUGE = "100000000000"


@pytest.mark.parametrize(
    ("module", "args", "words"),
    [
        ("qcsac.train", ["--num-envs", HUGE], ["--num-envs 100000000000 needs about", "GiB; this machine has"]),
        ("qcsac.train", ["--hidden", "10000000"], ["--hidden 10000000 (the networks", "GiB"]),
        ("qcsac.train", ["--buffer-size", HUGE], ["--buffer-size 100000000000", "GiB"]),
        ("qcsac.evaluate", ["{policy}", "--episodes", HUGE], ["--episodes 100000000000 needs about"]),
        ("qcsac.rollout", ["--episodes", HUGE], ["--episodes 100000000000 needs about"]),
        ("qcsac.render", ["--pixels-per-metre", "100000", "--out", "{tmp}/e.gif"], ["--pixels-per-metre 100000 ("]),
    ],
)
def test_sizes_beyond_this_machine_are_refused_before_they_are_allocated(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], module: str, args: list[str], words: list[str]
) -> None:
    policy = Path(__file__).resolve().parents[1] / "results/v3-pilot/runs/qcsac-full-s0-5ad72e"
    argv = [a.replace("{tmp}", str(tmp_path)).replace("{policy}", str(policy)) for a in args]
    if module == "qcsac.train":
        argv += ["--out", str(tmp_path / "run")]
    status = exit_status(lambda: importlib.import_module(module).main(argv))
    one_line_error(capsys, status, f"python -m {module}", *words)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("num_envs", [10**11, 2**64, 2**70])
def test_a_batch_of_any_size_is_made_or_refused_by_name(num_envs: int) -> None:
    from qcsac.sim import BatchSim

    with pytest.raises(ValueError, match=f"num_envs {num_envs} needs about .* GiB; this machine has"):
        BatchSim(num_envs)


@pytest.mark.parametrize("module", EVAL_SEED_COMMANDS)
@pytest.mark.parametrize(("seed", "words"), [("-1", "got -1"), ("99999999999999999999", "got 99999999999999999999")])
def test_an_evaluation_seed_out_of_range_is_refused_as_typed(
    module: str, seed: str, words: str, capsys: pytest.CaptureFixture[str]
) -> None:
    status = importlib.import_module(module).main(["--seed", seed])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and "--seed" in err and "[0, 2**62)" in err and words in err, err


def test_evaluate_and_render_take_the_policy_either_way(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """evaluate took the policy first and render as --policy: both take both now."""
    from qcsac import evaluate

    policy = str(Path(__file__).resolve().parents[1] / "results/v3-pilot/runs/qcsac-full-s0-5ad72e")
    for argv in ([policy], ["--policy", policy]):
        assert evaluate.main([*argv, "--episodes", "2", "--no-oracle", "--threads", "1"]) == 0
    out = tmp_path / "e.gif"
    assert render.main(["zero", "--out", str(out), "--scenario", '{"kick_impulse": 1400.0}']) == 0 and out.exists()
    capsys.readouterr()
    status = exit_status(lambda: render.main(["zero", "--policy", "random", "--out", str(tmp_path / "x.gif")]))
    one_line_error(capsys, status, render.PROG, "two policies given: zero and --policy random")
    status = exit_status(lambda: evaluate.main(["--episodes", "2"]))
    one_line_error(capsys, status, "python -m qcsac.evaluate", "no policy given")


def test_videos_default_to_gif_everywhere(capsys: pytest.CaptureFixture[str]) -> None:
    from qcsac import evaluate

    assert render.parse_args(["--out-dir", "v"]).format == "gif"
    assert render.parse_args([]).out.suffix == ".gif"
    assert evaluate.main(["--help"]) == 0
    assert "(default: gif" in " ".join(capsys.readouterr().out.split())


@pytest.mark.parametrize(
    ("text", "words"), [("{not json", "not JSON"), ('{"rows": []}', "not the Rust benchmark's JSON")]
)
def test_bench_compare_reads_its_file_before_measuring(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, words: str
) -> None:
    import time

    from qcsac.bench import simulator

    bad = tmp_path / "bad.json"
    bad.write_text(text)
    start = time.perf_counter()
    status = simulator.main(["--compare", str(bad)])
    one_line_error(capsys, status, simulator.PROG, f"--compare {bad}", words)
    assert time.perf_counter() - start < 5.0  # the benchmark's minute never started


def test_the_readme_lists_every_command_and_sets_up_first() -> None:
    """Every module with a command line is in the README's table of commands, and set-up
    comes within the first 30 lines."""
    root = Path(__file__).resolve().parents[1]
    readme = (root / "README.md").read_text()
    commands = sorted(
        ".".join(p.relative_to(root / "python").with_suffix("").parts).removesuffix(".__main__")
        for p in (root / "python" / "qcsac").rglob("*.py")
        if "def _main(" in p.read_text()
    )
    # python -m qcsac.bench is bench/simulator.py's command.
    commands = [c.replace("qcsac.bench.simulator", "qcsac.bench") for c in commands]
    table = readme[readme.index("## Commands") : readme.index("## Layout")]
    assert len(commands) == 18 and all(f"| `{c}` |" in table for c in commands), commands
    assert readme.index("## Set-up") < len("\n".join(readme.splitlines()[:30]))


THREADS_COMMANDS = ["qcsac.train", "qcsac.evaluate", "qcsac.demos.__main__", "qcsac.oracle.__main__",
                    "qcsac.oracle.audit", "qcsac.oracle.adversary", "qcsac.oracle.demos", "qcsac.study.__main__",
                    "qcsac.sweep.__main__", "qcsac.bench.simulator", "qcsac.bench.sb3_sac"]  # fmt: skip


@pytest.mark.parametrize("module", THREADS_COMMANDS)
def test_threads_says_which_and_refuses_less_than_one(module: str, capsys: pytest.CaptureFixture[str]) -> None:
    command = importlib.import_module(module)
    assert command.main(["--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "simulator threads" in text or "torch threads" in text, text
    status = command.main(["--threads", "0"])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and "--threads" in err and "must be at least 1, got 0" in err, err


def test_bench_learner_is_one_door_to_the_learners_benchmark(capsys: pytest.CaptureFixture[str]) -> None:
    """``python -m qcsac.bench --learner`` is ``python -m qcsac.bench.learner``, options and all."""
    from qcsac.bench import learner, simulator

    assert simulator.main(["--learner", "--help"]) == 0
    via_bench = capsys.readouterr().out
    assert learner.main(["--help"]) == 0
    assert via_bench == capsys.readouterr().out and "--update-paths" in via_bench
