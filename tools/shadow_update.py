"""Does the fused update compute the eager one all along a real training run, not only
from initialisation (``tests/test_fused_update.py``)? For issue 28's equivalence runs:
where eager and fused runs of one seed part (they do, within a few hundred updates, as
runs on two CPUs do), this tells round-off compounding in a chaotic run from an update
that differs where training goes (large Q values, saturated actions, a grown demo set).

Trains one eager run (the run itself untouched: the same metrics.csv as without this
tool) and, every ``--every`` updates, takes the same step a second time with a fused
learner loaded from a copy of the eager learner's state, on the same batches, then
compares the two new states. Reported per check: the episode, the update, and for the
actor, the critics and log α the difference of the two new parameters relative to the
eager step's size, ‖θ_fused − θ_eager‖ / ‖θ_eager − θ_before‖ (fp32 round-off of a step
is ~1e-4 to 1e-3 of it; a different update is of order 1); whether both drew the same
noise (the generators' states after the step are equal).

    python tools/shadow_update.py --benchmark v3 --seed 1 --episodes 1000 --every 500 \\
        --out runs/shadow-s1 --json results/update-paths-v3/shadow-s1.json
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import json
import statistics
from pathlib import Path
from typing import Any

import torch

from qcsac.learn.learner import Learner
from qcsac.learn.settings import TrainSettings
from qcsac.learn.trainer import Trainer
from qcsac.learn.transitions import Batch


def _params(learner: Learner) -> dict[str, torch.Tensor]:
    flat = {name: torch.cat([p.detach().reshape(-1) for p in net.parameters()]) for name, net in
            (("actor", learner.actor), ("critic", learner.critic))}  # fmt: skip
    return flat | {"log_alpha": learner.log_alpha.detach().reshape(1).clone()}


class Shadow:
    """Wraps the trainer's eager ``learner.update``: every ``every``-th call, the fused step on the same batches too."""

    def __init__(self, eager: Learner, every: int, observation_size: int, action_size: int) -> None:
        self.eager, self.every, self.calls = eager, every, 0
        self.checks: list[dict[str, Any]] = []
        self.episode = 0
        rng = torch.get_rng_state()  # a Learner seeds torch's global generator; the run's draws must not move
        settings = eager.settings
        self.fused = Learner(dataclasses.replace(settings, update_path="fused"), observation_size, action_size)
        torch.set_rng_state(rng)
        self._update = eager.update

    def __call__(self, rl: Batch | None, demo: Batch | None) -> None:
        self.calls += 1
        if self.calls % self.every:
            self._update(rl, demo)
            return
        self.fused.load_state_dict(copy.deepcopy(self.eager.state_dict()))  # nothing shared with the eager run
        before = _params(self.eager)
        self.fused.update(rl, demo)
        self._update(rl, demo)
        after, shadow = _params(self.eager), _params(self.fused)
        check: dict[str, Any] = {"episode": self.episode, "update": self.calls}
        for name in after:
            step = float(torch.linalg.vector_norm(after[name] - before[name]))
            gap = float(torch.linalg.vector_norm(shadow[name] - after[name]))
            check[f"{name}_gap_per_step"] = gap / step if step > 0 else (0.0 if gap == 0 else float("inf"))
        check["same_noise"] = bool(torch.equal(self.fused.generator.get_state(), self.eager.generator.get_state()))
        self.checks.append(check)


def attach(trainer: Trainer, every: int) -> Shadow:
    """Shadows ``trainer``'s updates every ``every``-th one; each check notes the episode it fell in."""
    shadow = Shadow(trainer.learner, every, trainer.sim.observation_size, trainer.sim.action_size)
    trainer.learner.update = shadow  # type: ignore[method-assign]
    log_episode = trainer.log.episode

    def episode(row: dict[str, Any]) -> None:
        shadow.episode = int(row["episode"])
        log_episode(row)

    trainer.log.episode = episode  # type: ignore[method-assign]
    return shadow


def main() -> int:
    parser = argparse.ArgumentParser(prog="tools/shadow_update.py", description=(__doc__ or "").split("\n\n")[0])
    parser.add_argument("--benchmark", choices=("v2", "v3"), default="v3")
    parser.add_argument("--method", default="qcsac")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--every", type=int, default=500, help="updates between checks (default 500)")
    parser.add_argument("--out", type=Path, required=True, help="a new folder for the eager run")
    parser.add_argument("--json", type=Path, required=True, help="where the checks go (never over a file)")
    args = parser.parse_args()
    if args.json.exists() or args.out.exists():
        parser.error(f"{args.json if args.json.exists() else args.out} exists; results are never written over")
    torch.set_num_threads(1)
    settings = TrainSettings(benchmark=args.benchmark, method=args.method, seed=args.seed, episodes=args.episodes,
                             hidden=128, precision="fp32", eval_every=50, eval_episodes=100)  # fmt: skip
    trainer = Trainer(settings, args.out, threads=1)
    shadow = attach(trainer, args.every)
    summary = trainer.run(progress=True)
    gaps = {k: [c[k] for c in shadow.checks] for k in shadow.checks[0] if k.endswith("_gap_per_step")}
    report = {
        "settings": settings.to_dict(),
        "every": args.every,
        "run": summary,
        "checks": len(shadow.checks),
        "all_same_noise": all(c["same_noise"] for c in shadow.checks),
        "gap_per_step": {k: {"median": statistics.median(v), "max": max(v)} for k, v in gaps.items()},
        "by_check": shadow.checks,
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(report, indent=1) + "\n")
    print(json.dumps({k: report[k] for k in ("checks", "all_same_noise", "gap_per_step")}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
