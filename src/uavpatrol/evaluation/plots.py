"""Report figures written as PNG files: error CDFs, per-model bars, the Fig. 4 comparison.

Uses matplotlib's object API with the Agg canvas (no pyplot state, no display needed).
Each function writes one file atomically and returns its path.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from uavpatrol.fileio import atomic_write_bytes

DPI = 110


def _save(fig: Figure, path) -> Path:
    FigureCanvasAgg(fig)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI, bbox_inches="tight")
    return atomic_write_bytes(path, buffer.getvalue())


def error_cdf(path, errors_by_model: dict[str, np.ndarray], tolerance: float, xlabel: str, title: str) -> Path:
    """Cumulative distribution of ``|error|`` per model, the accuracy tolerance marked."""
    fig = Figure(figsize=(6, 4))
    ax = fig.add_subplot()
    for name, errors in errors_by_model.items():
        e = np.sort(np.abs(np.asarray(errors, float)))
        if e.size:
            ax.step(e, np.arange(1, e.size + 1) / e.size, where="post", label=name)
    ax.axvline(tolerance, color="grey", linestyle="--", label=f"tolerance {tolerance:.3g}")
    ax.set(xlabel=xlabel, ylabel="fraction of samples", title=title, xlim=(0, 1), ylim=(0, 1.01))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    return _save(fig, path)


def metric_bars(path, report: dict) -> Path:
    """Bars of D / T accuracy and RMSE per model, the random baseline with its seed SD (n/a: no output)."""
    panels = (("acc_d", "D Acc."), ("acc_t", "T Acc."), ("rmse_d", "RMSE of D"), ("rmse_t", "RMSE of T"))
    names = ["Random"] + [m["name"] for m in report["models"]]
    fig = Figure(figsize=(10, 6))
    for i, (key, title) in enumerate(panels):
        ax = fig.add_subplot(2, 2, i + 1)
        random = report["random"]["table"][key]
        values = [random["mean"]] + [m["table"][key] for m in report["models"]]
        present = [j for j, v in enumerate(values) if v is not None]
        x = np.arange(len(names))
        colours = ["grey"] + ["C0"] * len(report["models"])
        ax.bar(x[present], [values[j] for j in present], color=[colours[j] for j in present])
        if random["mean"] is not None:
            ax.errorbar([0], [random["mean"]], yerr=[random["sd"]], color="black", capsize=4)
        for j in set(range(len(names))) - set(present):
            ax.text(x[j], 0.02, "n/a", ha="center", fontsize=8)
        ax.set_xticks(x, names, rotation=20, fontsize=8)
        ax.set_title(title)
        ax.set_ylim(0, 1.05 if key.startswith("acc") else None)
        ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    return _save(fig, path)


def fig4_comparison(path, fig4: dict) -> Path:
    """Fig. 4 style: D accuracy against the angular tolerance, one line per model."""
    fig = Figure(figsize=(6, 4))
    ax = fig.add_subplot()
    for entry in fig4["models"]:
        accuracy = [np.nan if a is None else a for a in entry["accuracy"]]
        ax.plot(fig4["tolerances_deg"], accuracy, marker="o", label=entry["name"])
    ax.axvline(15.0, color="grey", linestyle="--", label="pi/12 (Table I)")
    title = "D accuracy: UAVPatrolNet vs 6 residual blocks"
    if fig4["missing"]:
        title += f" (missing: {', '.join(fig4['missing'])})"
    ax.set(xlabel="tolerance [deg]", ylabel="D accuracy", ylim=(0, 1.01), title=title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    return _save(fig, path)
