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


def plot_episodes(records: Sequence, path: str | Path, columns: int = 4) -> Path:
    """Top-down tracks of recorded episodes (usv_mj.tasks.episode.EpisodeRecord): ego, traffic, obstacles, path."""
    from matplotlib.patches import Circle, Polygon

    count = len(records)
    rows = max(1, -(-count // columns))
    fig, axes = plt.subplots(rows, min(columns, max(count, 1)), figsize=(4.2 * min(columns, max(count, 1)), 4.2 * rows),
                             squeeze=False)
    for ax in axes.flat[count:]:
        ax.axis("off")
    colours = {"success": "tab:green", "collision": "tab:red", "timeout": "tab:orange", "out_of_bounds": "tab:purple"}
    for ax, record in zip(axes.flat, records):
        for north, east, radius in record.circles:
            ax.add_patch(Circle((east, north), radius, color="0.55"))
        for polygon in record.meta.get("polygons", []):
            ax.add_patch(Polygon([(e, n) for n, e in polygon], closed=True, color="0.7"))
        path_points = record.waypoints
        start = record.eta[0, 0, :2]
        ax.plot([start[1], *path_points[:, 1]], [start[0], *path_points[:, 0]], "k--", lw=0.8, label="reference path")
        active = record.active.any(axis=0)
        for slot in range(1, record.num_vessels):
            if active[slot]:
                ax.plot(record.eta[:, slot, 1], record.eta[:, slot, 0], color="tab:blue", lw=0.7, alpha=0.6)
                ax.plot(record.eta[0, slot, 1], record.eta[0, slot, 0], ".", color="tab:blue", ms=4)
        outcome = record.meta.get("outcome", "?")
        ax.plot(record.eta[:, 0, 1], record.eta[:, 0, 0], color=colours.get(outcome, "k"), lw=1.6, label="ego")
        ax.plot(*start[::-1], "k^", ms=6)
        metrics = record.meta.get("metrics", {})
        ax.set_title(f"ep {metrics.get('env', '?')}.{metrics.get('episode', '?')}: {outcome}, "
                     f"min d {metrics.get('min_distance', float('nan')):.0f} m", fontsize=9)
        h, w = record.meta.get("map_size", [1000.0, 1000.0])
        ax.set(xlim=(0, w), ylim=(0, h), xlabel="east (m)", ylabel="north (m)")
        ax.set_aspect("equal")
        ax.grid(alpha=0.2)
    axes.flat[0].legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
