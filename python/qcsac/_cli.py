"""What every command line here shares: one-line errors and exit status 2 for user mistakes.

``run(main, argv)`` calls ``main`` and turns the mistakes a user can make — a bad
argument, an unknown or invalid setting, a missing or corrupt file, a missing optional
package — into ``prog: error: <one line>`` on stderr and exit status 2, and Ctrl-C into
``prog: interrupted`` and 130. ``--debug`` (anywhere on the line) shows the traceback
as well, with the same exit status. ``Parser`` is an ``argparse.ArgumentParser`` whose own errors are one line too.
Every command's ``main(argv)`` is ``run`` of its own ``_main`` and returns the status (argparse's
own exits included) rather than raising ``SystemExit``.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import traceback
from collections.abc import Callable
from typing import Any, NoReturn

from qcsac.extras import MissingExtraError

USAGE_ERROR = 2
INTERRUPTED = 130

DEBUG_FLAG = "--debug"


class UsageError(Exception):
    """A mistake in what the user asked for; the message is the line to print."""


def plain(text: str) -> str:
    """Docstring text as help text: Sphinx roles and literal quotes dropped (":data:`X`" → "X")."""
    return re.sub(r":\w+:`~?([^`]*)`", r"\1", text).replace("``", "")


class Parser(argparse.ArgumentParser):
    """An argument parser that reports a mistake in one line, accepts ``--debug`` and shows
    docstring text plain."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        if kwargs.get("description"):
            kwargs["description"] = plain(kwargs["description"])
        super().__init__(*args, **kwargs)
        self.add_argument(DEBUG_FLAG, action="store_true", help="show the full traceback on an error")

    def error(self, message: str) -> NoReturn:
        """``prog: error: message (see --help)`` and exit status 2."""
        self.exit(USAGE_ERROR, f"{self.prog}: error: {message} (see --help)\n")


def add_benchmark(parser: argparse.ArgumentParser, unset: str | None = None) -> None:
    """``--benchmark {v2,v3}``: the rules' version a command plays by. Not given, it is
    ``qcsac.sim.DEFAULT_BENCHMARK``, or None where ``unset`` says what that means (``"the run's"``)."""
    from qcsac.sim import BENCHMARKS, DEFAULT_BENCHMARK

    parser.add_argument(
        "--benchmark",
        choices=BENCHMARKS,
        default=None if unset else DEFAULT_BENCHMARK,
        help="benchmark version whose rules to play by: v2, the paper's (Table I, Fig. 7), or v3, with the "
        f"grip window, for new work (default: {unset or DEFAULT_BENCHMARK})",
    )


EVAL_SEEDS = 2**62
"""Evaluation seeds are integers in [0, EVAL_SEEDS): each becomes a simulator seed above
``qcsac.scoring.EVAL_SEED_BASE`` (2**62), which must stay a 64-bit seed."""


def add_eval_seed(parser: argparse.ArgumentParser, what: str = "which test set") -> None:
    """``--seed S``, the evaluation seed (``dest="eval_seed"``): which test set, as
    ``qcsac.evaluate --seed S``; refused by value outside [0, 2**62)."""

    def eval_seed(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
        if not 0 <= value < EVAL_SEEDS:
            raise argparse.ArgumentTypeError(f"must be in [0, 2**62), got {value}")
        return value

    parser.add_argument(
        "--seed", dest="eval_seed", type=eval_seed, default=0, metavar="S", help=f"evaluation seed: {what} (default: 0)"
    )


def at_least_one(text: str) -> int:
    """An argparse type: a whole number ≥ 1 (a count of threads, workers, episodes)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


THREADS_HELP = {
    "simulator": "simulator threads: rayon's, stepping the batch (default: {default}; results do not depend on it)",
    "torch": "torch threads of the learner (default: {default}; one per process: docs/learners.md, threads)",
}


def add_threads(
    parser: argparse.ArgumentParser, which: str, default: int | None = None, *, many: bool = False, help: str = ""
) -> None:
    """``--threads``, saying which threads it sets (``which``: ``"simulator"`` or ``"torch"``),
    each a whole number ≥ 1; ``many``: a list of counts to measure (bench)."""
    shown = "all cores" if default is None else str(default)
    parser.add_argument(
        "--threads",
        type=at_least_one,
        nargs="+" if many else None,
        default=default,
        metavar="K",
        help=help or THREADS_HELP[which].format(default=shown),
    )


def add_policy(parser: argparse.ArgumentParser, what: str, default: str | None = None) -> None:
    """The policy a command plays, as the first argument or as ``--policy`` (either spelling in
    every command that takes one); :func:`chosen_policy` reads it."""
    parser.add_argument("policy", nargs="?", default=None, metavar="POLICY", help=what)
    parser.add_argument("--policy", dest="policy_flag", default=None, metavar="POLICY", help="the same, as an option")
    parser.set_defaults(policy_default=default)


def chosen_policy(parser: argparse.ArgumentParser, args: argparse.Namespace) -> str:
    """The policy :func:`add_policy`'s arguments name (an error if none or two different)."""
    first, flag = args.policy, args.policy_flag
    if first is not None and flag is not None and first != flag:
        parser.error(f"two policies given: {first} and --policy {flag}")
    chosen = first or flag or args.policy_default
    if chosen is None:
        parser.error("no policy given: name it first (POLICY) or with --policy")
    return str(chosen)


def json_object(text: str) -> dict[str, Any]:
    """An argparse type: a JSON object (``--config '{"road": {"friction": 1.0}}'``)."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as err:
        raise argparse.ArgumentTypeError(f"not JSON ({err.msg} at character {err.pos}): {text!r}") from err
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError(f"expected a JSON object, got {text!r}")
    return value


def run(main: Callable[[list[str] | None], int], argv: list[str] | None, prog: str) -> int:
    """``main(argv)``'s status, with user mistakes and Ctrl-C reported in one line."""
    args = sys.argv[1:] if argv is None else argv
    try:
        return main(argv)
    except SystemExit as stop:  # argparse's --help and its errors, already printed: the status, returned
        if stop.code is None or isinstance(stop.code, int):
            return stop.code or 0
        print(stop.code, file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        if DEBUG_FLAG in args:
            traceback.print_exc()
        print(f"{prog}: interrupted", file=sys.stderr)
        return INTERRUPTED
    except (UsageError, MissingExtraError, FileNotFoundError, FileExistsError, ValueError, TypeError) as err:
        if DEBUG_FLAG in args:
            traceback.print_exc()
        print(f"{prog}: error: {_one_line(err)}", file=sys.stderr)
        return USAGE_ERROR


def _one_line(err: BaseException) -> str:
    text = " ".join(str(err).split())
    if isinstance(err, FileNotFoundError) and err.filename is not None and str(err.filename) not in text:
        text = f"{text}: {err.filename}"
    return text or type(err).__name__
