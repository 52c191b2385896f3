"""The study's figure: held-out success and return against training episodes and hours."""

from __future__ import annotations

from pathlib import Path

from qcsac.extras import require
from qcsac.study.records import RunRecord

STYLES = ("-", "--", ":", "-.")


def plot_curves(groups: dict[str, list[RunRecord]], out: Path, title: str | None = None) -> None:
    """Three panels, a colour per group and a line style per seed: held-out success
    rate and mean return against training episodes, and success against training
    wall-clock hours (what a budget buys)."""
    matplotlib = require("matplotlib", "study", "the study's figure")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2), constrained_layout=True)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for g, (label, runs) in enumerate(groups.items()):
        colour = colours[g % len(colours)]
        for run in runs:
            if not run.curve:
                continue
            ep = [p.episode for p in run.curve]
            success = [100 * p.success_rate for p in run.curve]
            style = dict(color=colour, linestyle=STYLES[run.seed % len(STYLES)], linewidth=1.6)
            line_label = f"{label}, seed {run.seed}"
            axes[0].plot(ep, success, label=line_label, **style)
            returns = [p.mean_return for p in run.curve]
            if all(r is not None for r in returns):
                axes[1].plot(ep, returns, **style)
            axes[2].plot([p.wall_s / 3600 for p in run.curve], success, **style)
    axes[0].set(xlabel="training episodes", ylabel="held-out success [%]", title="success")
    axes[1].set(xlabel="training episodes", ylabel="held-out mean return", title="return")
    axes[2].set(xlabel="training wall-clock [h]", ylabel="held-out success [%]", title="success per hour")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="upper left")
    if title:
        fig.suptitle(title)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
