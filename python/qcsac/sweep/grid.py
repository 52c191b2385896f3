"""The runs of a sweep: a grid of methods × ablations × seeds, or a file of argument sets.

Each run is a :class:`RunSpec`: a name, the :class:`~qcsac.learn.settings.TrainSettings`
arguments it gives (only those given, as ``python -m qcsac.train`` receives them) and its
folder ``ROOT/NAME``. The name is ``{method}-{ablation}-s{seed}`` for QC-SAC and
``{method}-s{seed}`` for the baselines (an ablation is a QC-SAC notion), plus a digest of
any other argument except the :data:`~qcsac.learn.settings.RESUMABLE` ones: raising
``episodes`` on a rerun finds the same folders and extends the runs, while a different
``hidden`` makes different runs. Every argument set is checked against ``TrainSettings``
here, so a typo is one error before anything starts, not N broken runs.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from qcsac._cli import UsageError
from qcsac.learn import flags
from qcsac.learn.flags import DEFAULTS, FIELDS
from qcsac.learn.settings import RESUMABLE, TrainSettings
from qcsac.sim import UNNAMED_BENCHMARK

IDENTITY = ("method", "ablation", "seed")
"""Settings spelled out in a run's name; the digest covers the others."""
NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")


@dataclass(frozen=True)
class RunSpec:
    """One training run of a sweep."""

    name: str
    """Folder name under the sweep's root, unique in the sweep."""
    args: dict[str, Any]
    """``TrainSettings`` arguments given to the run (the rest are train's defaults)."""
    out: Path
    """The run folder."""

    @property
    def target_episodes(self) -> int:
        """Training episodes the run must reach to be finished."""
        return int(self.args.get("episodes", DEFAULTS.episodes))

    def train_flags(self) -> list[str]:
        """``self.args`` as ``python -m qcsac.train`` options."""
        return flags.to_flags(self.args)


def parse_assignments(items: Iterable[str]) -> dict[str, Any]:
    """``["episodes=20", "fer=false", 'config={"road": {"friction": 1.0}}']`` as typed settings."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip().replace("-", "_")
        if not sep or not key:
            raise UsageError(f"--set takes KEY=VALUE, got {item!r}")
        _check_key(key, "--set")
        try:
            out[key] = flags.from_text(key, text)
        except ValueError as err:
            raise UsageError(f"--set {key}= {err}") from err
    return out


def _check_key(key: str, where: str) -> None:
    if key in ("out", "resume", "force", "json"):
        raise UsageError(f"{where}: {key} is chosen by the sweep (each run's folder is ROOT/NAME)")
    if key not in FIELDS:
        raise UsageError(f"{where}: {key!r} is not a training setting (see python -m qcsac.train --help)")


def _check_types(args: Mapping[str, Any], where: str) -> None:
    """Types as train's command line would parse them, so a file's ``hidden = 32.0`` fails here."""
    for key, value in args.items():
        _check_key(key, where)
        if not flags.check_value(key, value):
            raise UsageError(f"{where}: {key} = {value!r} has the wrong type")


def validate(args: Mapping[str, Any], where: str) -> None:
    """A :class:`UsageError` naming ``where`` unless ``TrainSettings(**args)`` is a valid run."""
    _check_types(args, where)
    try:
        TrainSettings(**args)
    except (TypeError, ValueError) as err:
        raise UsageError(f"{where}: {err}") from err


def run_name(args: Mapping[str, Any]) -> str:
    """``qcsac-full-s0``, ``sac-s3``, or with other settings ``qcsac-full-s0-1a2b3c``.

    The benchmark version is in the digest, given or not, except v2: folders named before
    versions existed are v2 runs, so a v2 run keeps the name it always had and a run of any
    other version never takes one of theirs."""
    method = args.get("method", DEFAULTS.method)
    seed = args.get("seed", DEFAULTS.seed)
    name = f"{method}-{args.get('ablation', DEFAULTS.ablation)}-s{seed}" if method == "qcsac" else f"{method}-s{seed}"
    rest = {k: v for k, v in args.items() if k not in IDENTITY and k not in RESUMABLE and k != "benchmark"}
    benchmark = args.get("benchmark", DEFAULTS.benchmark)
    if benchmark != UNNAMED_BENCHMARK:
        rest["benchmark"] = benchmark
    if rest:
        text = json.dumps(rest, sort_keys=True, separators=(",", ":"))
        name += "-" + hashlib.sha256(text.encode()).hexdigest()[:6]
    return name


def expand_grid(
    methods: Iterable[str], ablations: Iterable[str], seeds: Iterable[int], extra: Mapping[str, Any], root: Path
) -> list[RunSpec]:
    """Methods × ablations × seeds, method-major; ablations apply to QC-SAC only, so a
    baseline runs once per seed. ``extra`` is given to every run."""
    ablations = list(dict.fromkeys(ablations))
    sets = []
    for method in dict.fromkeys(methods):
        for ablation in ablations if method == "qcsac" else [None]:
            for seed in dict.fromkeys(seeds):
                identity = {"method": method, "seed": seed} | ({} if ablation is None else {"ablation": ablation})
                sets.append({**identity, **extra})
    return specs_from(sets, root)


def read_file(path: Path, extra: Mapping[str, Any], root: Path) -> list[RunSpec]:
    """The argument sets of a JSON file (a list of objects, or ``{"run": [...]}``) or a TOML
    file (``[[run]]`` tables); a set may name its run with ``name``. ``extra`` (``--set``)
    overrides every set. TOML needs Python ≥ 3.11 (``tomllib``) or the ``tomli`` package."""
    text = path.read_text()
    if path.suffix == ".toml":
        data: Any = _toml().loads(text)
    elif path.suffix == ".json":
        try:
            data = json.loads(text)
        except json.JSONDecodeError as err:
            raise UsageError(f"{path}: not JSON ({err.msg}, line {err.lineno})") from err
    else:
        raise UsageError(f"{path}: a run file is .json or .toml")
    if isinstance(data, dict) and set(data) == {"run"}:
        data = data["run"]
    if not isinstance(data, list) or not data or not all(isinstance(s, dict) for s in data):
        raise UsageError(f'{path}: expected a non-empty list of argument sets ([[run]] tables, or {{"run": [...]}})')
    return specs_from([{**s, **extra} for s in data], root, where=str(path))


def _toml() -> Any:
    for module in ("tomllib", "tomli"):
        try:
            return importlib.import_module(module)
        except ImportError:
            continue
    raise UsageError("a TOML run file needs Python >= 3.11 or the tomli package; JSON works everywhere")


def specs_from(sets: Iterable[Mapping[str, Any]], root: Path, where: str = "run") -> list[RunSpec]:
    """Validated, named runs under ``root``; two runs of one name are an error."""
    specs: list[RunSpec] = []
    seen: dict[str, int] = {}
    for i, given in enumerate(sets):
        args = {k: v for k, v in given.items() if k != "name"}
        label = f"{where} #{i + 1}"
        validate(args, label)
        name = given.get("name", run_name(args))
        if not isinstance(name, str) or not NAME.fullmatch(name):
            raise UsageError(f"{label}: name {name!r} must be letters, digits, '.', '_' or '-'")
        if name in seen:
            raise UsageError(f"{label}: run {name!r} is also #{seen[name]}; give the sets different settings or names")
        seen[name] = i + 1
        specs.append(RunSpec(name, args, root / name))
    return specs
