"""The one plot both learning-curve benchmarks draw: a metric with its 95% interval against training steps."""

from __future__ import annotations

from pathlib import Path


def plot_curve(curve: list[dict], key: str, label: str, ylabel: str, refs: list[tuple[float, str, dict]],
               path: Path) -> None:  # fmt: skip
    """``curve`` rows hold ``step``, ``key`` and ``key + "_ci"``; ``refs`` are horizontal lines (y, label, style)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    values = [r[key] for r in curve]
    err = [[v - r[f"{key}_ci"][0] for v, r in zip(values, curve)], [r[f"{key}_ci"][1] - v for v, r in zip(values, curve)]]
    ax.errorbar([r["step"] for r in curve], values, yerr=err, marker="o", capsize=3, label=label)
    for y, ref_label, style in refs:
        ax.axhline(y, label=ref_label, **style)
    ax.set_xlabel("training step")
    ax.set_ylabel(ylabel)
    ax.set_ylim(0, 1)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
