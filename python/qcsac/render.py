"""``python -m qcsac.render``: watch a policy drive: videos with a HUD, and contact sheets.

    python -m qcsac.render --policy runs/x --seed 0 --out runs/x.mp4                   # a trained policy
    python -m qcsac.render --policy demonstrator --episodes 4 --out-dir runs/videos    # one file per episode
    python -m qcsac.render --policy random --out runs/random.gif --sheet runs/random.png --camera fixed

``--policy`` is a run directory, ``policy.pt``, ``checkpoint.pt`` or Stable-Baselines3
``.zip`` (anything ``qcsac.load_policy`` reads), or ``zero``, ``random`` or
``demonstrator``. The episodes are ``qcsac.evaluate``'s: ``--seed S`` is the evaluation
seed, as evaluate's, and ``--test-episode K`` (default 0) the first test episode shown,
its scenario pinned, so a deterministic policy drives it as evaluate scored it (the
random driver's actions are seeded by S too). ``--scenario`` pins a scenario of your own
instead. ``--out`` writes test episode K to one .gif or .mp4 file; ``--out-dir`` writes
``--episodes`` files, test episodes K, K + 1, …, named by index and outcome
(``qcsac.recording.record_episodes``). MP4 needs ``pip install 'qcsac[video]'``.
"""

from __future__ import annotations

import sys
from dataclasses import asdict
from pathlib import Path
from typing import Any

from qcsac._cli import Parser, UsageError, add_benchmark, add_eval_seed, add_policy, chosen_policy, json_object, run
from qcsac._io import write_json
from qcsac._memory import check_fits
from qcsac.drivers import DEMONSTRATOR, POLICY_NAMES, named_policy
from qcsac.policy import scoring_benchmark, trained_benchmark
from qcsac.recording import FORMATS, record_episode, record_episodes
from qcsac.sim import DEFAULT_BENCHMARK, BatchSim, Policy, episode_steps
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
    add_policy(parser, "zero, random, demonstrator, or a trained policy's path (default zero)", default="zero")
    add_eval_seed(parser, "whose test episodes are shown, as qcsac.evaluate's, and the random driver's")
    parser.add_argument(
        "--test-episode",
        type=int,
        default=0,
        metavar="K",
        help="the first of qcsac.evaluate's test episodes shown (default 0)",
    )
    target = parser.add_mutually_exclusive_group()
    target.add_argument("--out", type=Path, help="one episode to this .gif or .mp4 (default runs/episode.gif)")
    target.add_argument("--out-dir", type=Path, help="--episodes videos into this folder, named by index and outcome")
    parser.add_argument("--episodes", type=int, default=1, help="episodes for --out-dir (default 1)")
    parser.add_argument(
        "--format",
        choices=FORMATS,
        default="gif",
        help="video format for --out-dir (default gif, as --out's; mp4 needs ffmpeg)",
    )
    parser.add_argument("--sheet", type=Path, help="with --out: also write the episode's contact sheet (PNG)")
    parser.add_argument("--sheets", action="store_true", help="with --out-dir: a contact sheet beside each video")
    parser.add_argument("--camera", choices=("follow", "fixed"), default="follow", help="follow the car or hold still")
    parser.add_argument("--pixels-per-metre", type=float, default=View.pixels_per_metre, help="scale (default 12)")
    parser.add_argument("--no-hud", action="store_true", help="the road alone, no HUD panel")
    parser.add_argument("--scenario", type=json_object, help="pin the scenario, e.g. '{\"kick_impulse\": -1200}'")
    parser.add_argument("--config", type=json_object, help="simulator overrides as JSON")
    add_benchmark(parser, unset="a trained policy's own, else v3")
    parser.add_argument("--json", type=Path, help="also write the episode summary here")
    args = parser.parse_args(argv)
    args.policy = chosen_policy(parser, args)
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
    if args.test_episode < 0:
        parser.error(f"--test-episode must be at least 0, got {args.test_episode}")
    if args.scenario is not None and args.test_episode != 0:
        parser.error("--scenario pins a scenario of your own: --test-episode picks one of evaluate's instead")
    return args


def _main(argv: list[str] | None = None) -> int:
    """Records the episodes the command line asks for; returns the exit status."""
    args = parse_args(argv)
    fixed_x = -View.behind if args.camera == "fixed" else None
    view = View(pixels_per_metre=args.pixels_per_metre, fixed_x=fixed_x, hud=not args.no_hud)
    width, height = view.size(float(BatchSim(1, seed=0, config=args.config, threads=1).scene(0)["road_half_width"]))
    # An episode's frames are kept until it is written (a GIF's quantized, a sheet's in RGB):
    # refused before the first is drawn.
    frames = episode_steps(args.config) + 1
    per_frame = width * height * (1 + (3 if args.sheet or args.sheets else 0))
    check_fits(f"--pixels-per-metre {args.pixels_per_metre:g} ({width} × {height} px frames)", frames * per_frame)
    policy = policy_from(args.policy, args.eval_seed, args.config)
    trained = Path(args.policy).exists()
    benchmark = (
        scoring_benchmark(args.policy, args.benchmark, trained_benchmark(args.policy))
        if trained
        else args.benchmark or DEFAULT_BENCHMARK
    )
    title = Path(args.policy).name if trained else args.policy
    count = 1 if args.out is not None else args.episodes
    if args.scenario is None:
        from qcsac.scoring import evaluation_scenarios

        shown = evaluation_scenarios(args.test_episode + count, args.eval_seed, args.config, threads=1)[
            args.test_episode :
        ]
        title = f"{title}  test {args.test_episode}" if count == 1 else title
    else:
        shown = [args.scenario] * count
    if args.out is not None:
        episode = record_episode(
            policy,
            args.out,
            seed=args.eval_seed,
            config=args.config,
            scenario=shown[0],
            view=view,
            sheet=args.sheet,
            title=title,
            benchmark=benchmark,
        )
        print(f"{args.policy}: {episode.outcome} after {episode.steps} steps, return {episode.episode_return:.1f}")
        print(f"  -> {episode.path}" + (f", {args.sheet}" if args.sheet else ""))
        summary: Any = asdict(episode)
    else:
        paths = record_episodes(
            policy,
            args.out_dir,
            seed=args.eval_seed,
            episodes=args.episodes,
            config=args.config,
            scenarios=shown,
            fmt=args.format,
            view=view,
            contact_sheets=args.sheets,
            title=title,
            benchmark=benchmark,
        )
        for path in paths:
            print(path)
        summary = {"videos": [str(p) for p in paths]}
    if args.scenario is None:
        summary |= {"test_episode": args.test_episode, "seed": args.eval_seed}
        summary |= {"scenario": shown[0]} if count == 1 else {"scenarios": shown}
    if args.json is not None:
        write_json(args.json, summary)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point (``qcsac-render``): one-line errors (exit 2), Ctrl-C 130."""
    return run(_main, argv, PROG)


if __name__ == "__main__":
    sys.exit(main())
