"""The label-error figure of the paper's Fig. 3(b): a histogram of direction errors [deg]
with the cumulative share of frames over it. I/O edge (matplotlib, PNG)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)

from uavpatrol.fileio import ensure_writable_parent  # noqa: E402
from uavpatrol.labeling.evaluate import cumulative_share  # noqa: E402


def plot_error_distribution(errors_deg, path, title: str = "Auto-label direction error") -> Path:
    """Write the figure for ``errors_deg`` to ``path`` (PNG) and return the path."""
    edges, counts, cumulative = cumulative_share(errors_deg)
    path = Path(path)
    ensure_writable_parent(path)
    figure, bars = plt.subplots(figsize=(6.4, 4.0), dpi=120)
    bars.bar(edges[:-1], counts, width=edges[1] - edges[0], align="edge", color="#9bb7d4",
             edgecolor="#4a6f96", label="frames")
    bars.set_xlabel("direction error [deg]")
    bars.set_ylabel("frames")
    share = bars.twinx()
    share.plot(edges[1:], cumulative * 100.0, color="#1f4e9c", marker=".", label="cumulative")
    share.axvline(5.0, color="#c0392b", linestyle="--", linewidth=1)
    share.set_ylim(0, 101)
    share.set_ylabel("cumulative share [%]")
    bars.set_title(f"{title} ({len(errors_deg)} frames)")
    figure.tight_layout()
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    figure.savefig(tmp, format="png")
    plt.close(figure)
    tmp.replace(path)
    return path
