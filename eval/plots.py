"""Matplotlib figures of manoeuvring trials (north up, east right, metres)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def plot_trial(results: Sequence, path: str | Path, title: str | None = None) -> Path:
    """One figure of a trial for one or more vessels: track (north vs east), heading and speed."""
    fig, (ax_track, ax_heading, ax_speed) = plt.subplots(1, 3, figsize=(15, 4.6))
    for result in results:
        tr = result.trajectory
        ax_track.plot(tr["east"], tr["north"], label=result.vessel)
        ax_track.plot(tr["east"][:1], tr["north"][:1], "k.", ms=4)
        ax_heading.plot(tr["t"], tr["heading_deg"] - tr["heading_deg"][0], label=result.vessel)
        ax_speed.plot(tr["t"], (tr["u"] ** 2 + tr["v"] ** 2) ** 0.5, label=result.vessel)
    ax_track.set(xlabel="east (m)", ylabel="north (m)", title="track")
    ax_track.set_aspect("equal", adjustable="datalim")
    ax_heading.set(xlabel="t (s)", ylabel="heading change (deg, starboard +)", title="heading")
    ax_speed.set(xlabel="t (s)", ylabel="speed through water |(u, v)| (m/s)", title="speed")
    for ax in (ax_track, ax_heading, ax_speed):
        ax.grid(alpha=0.3)
    ax_track.legend(fontsize=8)
    fig.suptitle(title or f"{results[0].spec.trial} trial")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
