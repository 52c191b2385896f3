"""``python -m qcsac.render``: watch a policy drive: videos with a HUD, and contact sheets.

    python -m qcsac.render --policy runs/x --seed 0 --out runs/x.mp4                   # a trained policy
    python -m qcsac.render --policy demonstrator --episodes 4 --out-dir runs/videos    # one file per episode
    python -m qcsac.render --policy random --out runs/random.gif --sheet runs/random.png --camera fixed

``--policy`` is a run directory, ``policy.pt``, ``checkpoint.pt`` or Stable-Baselines3
``.zip`` (anything ``qcsac.load_policy`` reads), or ``zero``, ``random`` or
``demonstrator``. Episode e of ``--seed`` s is the first episode of env e of
``BatchSim(n, seed=s)``: a training-style seed, not ``qcsac.evaluate``'s test set.
``--test-episode K`` plays evaluate's test episode K of evaluation seed ``--seed``
instead (its scenario pinned, so a deterministic policy drives it as evaluate scored it).
``--out`` writes episode 0 to one .gif or .mp4 file;
``--out-dir`` writes ``--episodes`` files named by index and outcome
(``qcsac.recording.record_episodes``). MP4 needs ``pip install 'qcsac[video]'``.
"""

from __future__ import annotations

import sys
from dataclasses import asdict
from pathlib import Path
from typing import Any

from qcsac._cli import Parser, UsageError, json_object, run
from qcsac._io import write_json
from qcsac.drivers import DEMONSTRATOR, POLICY_NAMES, named_policy
from qcsac.recording import FORMATS, record_episode, record_episodes
from qcsac.sim import BatchSim, Policy
from qcsac.topdown import View

PROG = "python -m qcsac.render"


def policy_from(name: str, seed: int, config: dict[str, Any] | None) -> Policy:
    """A reference policy by name, else the trained policy at that path."""
    if name in (*POLICY_NAMES, DEMONSTRATOR):
        return named_policy(name, seed, config)
    if not Path(name).exists():
        raise UsageError(f"--policy {name}: no such file or directory, and not one of {[*POLICY_NAMES, DEMONSTRATOR]}")
    from qcsac.policy import load_policy

    return load_policy(name)


def parse_args(argv: list[str] | None = None) -> Any:
    """The command line."""
    parser = Parser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument(
        "--policy", default="zero", help="zero, random, demonstrator, or a trained policy's path (default zero)"
    )
    parser.add_argument(
        "--seed",
        type=int,
        default=0,
        help="episode seed: scenarios and random actions (default 0); with --test-episode, the evaluation seed",
    )
    parser.add_argument(
        "--test-episode",
        type=int,
        default=None,
        metavar="K",
        help="play qcsac.evaluate's test episode K of evaluation seed --seed (with --out)",
    )
    target = parser.add_mutually_exclusive_group()
    target.add_argument("--out", type=Path, help="one episode to this .gif or .mp4 (default runs/episode.gif)")
    target.add_argument("--out-dir", type=Path, help="--episodes videos into this folder, named by index and outcome")
    parser.add_argument("--episodes", type=int, default=1, help="episodes for --out-dir (default 1)")
    parser.add_argument("--format", choices=FORMATS, default="mp4", help="video format for --out-dir (default mp4)")
    parser.add_argument("--sheet", type=Path, help="with --out: also write the episode's contact sheet (PNG)")
    parser.add_argument("--sheets", action="store_true", help="with --out-dir: a contact sheet beside each video")
    parser.add_argument("--camera", choices=("follow", "fixed"), default="follow", help="follow the car or hold still")
    parser.add_argument("--pixels-per-metre", type=float, default=View.pixels_per_metre, help="scale (default 12)")
    parser.add_argument("--no-hud", action="store_true", help="the road alone, no HUD panel")
    parser.add_argument("--scenario", type=json_object, help="pin the scenario, e.g. '{\"kick_impulse\": -1200}'")
    parser.add_argument("--config", type=json_object, help="simulator overrides as JSON")
    parser.add_argument("--json", type=Path, help="also write the episode summary here")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be at least 1, got {args.episodes}")
    if args.out is not None and args.out.suffix not in (".gif", ".mp4"):
        parser.error(f"--out must end in .gif or .mp4, got {args.out.name!r}")
    if args.pixels_per_metre <= 0:
        parser.error("--pixels-per-metre must be positive")
    if args.out_dir is None and args.episodes > 1:
        parser.error(
            f"--episodes {args.episodes} writes one video per episode: give --out-dir DIR instead of --out "
            "(--out writes one episode)"
        )
    if args.out_dir is None and args.out is None:
        args.out = Path("runs/episode.gif")
    if args.test_episode is not None:
        if args.test_episode < 0:
            parser.error(f"--test-episode must be at least 0, got {args.test_episode}")
        if args.scenario is not None or args.out_dir is not None:
            parser.error(
                "--test-episode pins its own scenario and writes one episode: not with --scenario or --out-dir"
            )
    return args


def main(argv: list[str] | None = None) -> int:
    """Records the episodes the command line asks for; returns the exit status."""
    args = parse_args(argv)
    BatchSim(1, seed=0, config=args.config, threads=1)
    fixed_x = -View.behind if args.camera == "fixed" else None
    view = View(pixels_per_metre=args.pixels_per_metre, fixed_x=fixed_x, hud=not args.no_hud)
    policy = policy_from(args.policy, args.seed, args.config)
    title = Path(args.policy).name if Path(args.policy).exists() else args.policy
    if args.test_episode is not None:
        from qcsac.scoring import evaluation_scenarios

        args.scenario = evaluation_scenarios(args.test_episode + 1, args.seed, args.config, threads=1)[-1]
        title = f"{title}  test {args.test_episode}"
    if args.out is not None:
        episode = record_episode(
            policy,
            args.out,
            seed=args.seed,
            config=args.config,
            scenario=args.scenario,
            view=view,
            sheet=args.sheet,
            title=title if args.test_episode is not None else "",
        )
        print(f"{args.policy}: {episode.outcome} after {episode.steps} steps, return {episode.episode_return:.1f}")
        print(f"  -> {episode.path}" + (f", {args.sheet}" if args.sheet else ""))
        summary: Any = asdict(episode)
    else:
        scenarios = None if args.scenario is None else [args.scenario] * args.episodes
        paths = record_episodes(
            policy,
            args.out_dir,
            seed=args.seed,
            episodes=args.episodes,
            config=args.config,
            scenarios=scenarios,
            fmt=args.format,
            view=view,
            contact_sheets=args.sheets,
            title=title,
        )
        for path in paths:
            print(path)
        summary = {"videos": [str(p) for p in paths]}
    if args.test_episode is not None:
        summary |= {"test_episode": args.test_episode, "eval_seed": args.seed, "scenario": args.scenario}
    if args.json is not None:
        write_json(args.json, summary)
    return 0


def cli(argv: list[str] | None = None) -> int:
    """``qcsac-render``: ``main`` with one-line errors."""
    return run(main, argv, PROG)


if __name__ == "__main__":
    sys.exit(cli())
