"""Matplotlib figures of manoeuvring trials (north up, east right, metres)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def plot_trial(results: Sequence, path: str | Path, title: str | None = None) -> Path:
    """A trial figure: one row per vessel with its track (north vs east), heading change and speed."""
    rows = len(results)
    fig, axes = plt.subplots(rows, 3, figsize=(15, 3.6 * rows), squeeze=False)
    for (ax_track, ax_heading, ax_speed), result in zip(axes, results):
        tr = result.trajectory
        ax_track.plot(tr["east"], tr["north"], color="tab:blue")
        ax_track.plot(tr["east"][:1], tr["north"][:1], "ko", ms=4, label="start")
        ax_track.set(xlabel="east (m)", ylabel="north (m)", title=f"{result.vessel}: track")
        ax_track.set_aspect("equal", adjustable="datalim")
        ax_heading.plot(tr["t"], tr["heading_deg"] - tr["heading_deg"][0], color="tab:orange")
        ax_heading.set(xlabel="t (s)", ylabel="heading change (deg, stbd +)", title=f"{result.vessel}: heading")
        ax_speed.plot(tr["t"], tr["u"], label="u (surge)")
        ax_speed.plot(tr["t"], tr["v"], label="v (sway, stbd +)")
        ax_speed.set(xlabel="t (s)", ylabel="m/s", title=f"{result.vessel}: body velocity")
        ax_speed.legend(fontsize=8)
        for ax in (ax_track, ax_heading, ax_speed):
            ax.grid(alpha=0.3)
    fig.suptitle(title or f"{results[0].spec.trial} trial")
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.4 / (3.6 * rows)))
    path = Path(path)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
