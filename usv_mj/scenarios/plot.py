"""Top-down picture of a scenario: north up, east right, metres (``usv-mj scenarios show``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from usv_mj.scenarios.distributions import KNOT
from usv_mj.scenarios.spec import BEHAVIOURS, ScenarioSpec

#: Colour of each behaviour archetype.
ARCHETYPE_COLOURS = {"compliant": "tab:green", "aggressive": "tab:orange", "erratic": "tab:purple",
                     "adversarial": "tab:red", "pursuer": "black"}
ENCOUNTER_LABELS = {"head_on": "HO", "crossing": "CR", "overtaking": "OT"}
#: Velocity arrows show this many seconds of travel.
ARROW_SECONDS = 30.0


def plot_scenario(spec: ScenarioSpec, path: str | Path) -> Path:
    """Write a PNG of the scenario: coastlines, obstacles, ego start/goal, reference path, traffic with velocity
    arrows (30 s of travel) coloured by archetype and labelled ``index:encounter`` (HO head-on, CR crossing, OT
    overtaking); a dotted line follows each vessel's track to its designed CPA, where a small cross marks the ego
    (they coincide unless the vessel was placed with a miss distance, as the sudden-swerve vessel is)."""
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, Polygon

    h, w = spec.static_map.size
    fig = Figure(figsize=(9.0, 6.4 * h / w + 0.6), dpi=120, layout="constrained")
    ax = fig.add_subplot()
    ax.set_facecolor("#e6f0f7")
    m = spec.static_map
    for coast in m.coastlines:
        ax.add_patch(Polygon(np.asarray(coast)[:, ::-1], closed=True, facecolor="#d8c9a3", edgecolor="#8c7a4f",
                             lw=0.8, zorder=1))
    occluders = {e.occluder for e in spec.events if e.kind == "ghost_vessel"}
    for k, (north, east, radius) in enumerate(m.circles):
        ax.add_patch(Circle((east, north), radius, facecolor="0.35", edgecolor="0.1", lw=0.5, zorder=2,
                            hatch="//" if k in occluders else None))
    for poly in m.polygons:
        ax.add_patch(Polygon(np.asarray(poly)[:, ::-1], closed=True, facecolor="0.35", edgecolor="0.1", lw=0.5,
                             zorder=2))
    wp = np.asarray(spec.reference_path)
    ax.plot(wp[:, 1], wp[:, 0], "-", color="tab:red", lw=1.4, zorder=3, label="reference path (Theta*)")
    ax.plot(wp[1:-1, 1], wp[1:-1, 0], "o", color="tab:red", ms=2.5, zorder=3)
    scale = ARROW_SECONDS
    start, goal, ego = np.asarray(spec.ego.start), np.asarray(spec.ego.goal), spec.ego
    v_ego = ego.speed * np.array([np.cos(ego.heading), np.sin(ego.heading)])
    ax.plot(start[1], start[0], "s", color="tab:blue", ms=7, zorder=5, label=f"ego start ({ego.vessel})")
    ax.arrow(start[1], start[0], v_ego[1] * scale, v_ego[0] * scale, color="tab:blue", width=0.003 * w, zorder=5,
             length_includes_head=True)
    ax.plot(goal[1], goal[0], "*", color="tab:blue", ms=13, zorder=5, label="goal")
    for i, v in enumerate(spec.traffic):
        colour = ARCHETYPE_COLOURS[v.behaviour]
        p, vel = np.asarray(v.position), v.velocity
        if v.intercept is not None:  # dotted: its track to the designed CPA; cross: the ego there
            at_cpa = v.position_at(v.intercept_time_s)
            ax.plot([p[1], at_cpa[1]], [p[0], at_cpa[0]], ":", color=colour, lw=0.7, zorder=3)
            ax.plot(v.intercept[1], v.intercept[0], "x", color=colour, ms=4, zorder=3)
        ax.plot(p[1], p[0], "o", color=colour, ms=4, zorder=4)
        ax.arrow(p[1], p[0], vel[1] * scale, vel[0] * scale, color=colour, width=0.002 * w, zorder=4,
                 length_includes_head=True)
        ax.annotate(f"{i}:{ENCOUNTER_LABELS[v.encounter]}", (p[1], p[0]), xytext=(3, 3), textcoords="offset points",
                    fontsize=6.5, color=colour, zorder=6)
    handles, _ = ax.get_legend_handles_labels()
    handles += [Line2D([], [], color=ARCHETYPE_COLOURS[b], marker="o", ms=4, lw=1.5, label=b) for b in BEHAVIOURS]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small", frameon=False)
    notes = [f"current {spec.current.speed:.2f} m/s → {spec.current.direction_deg:.0f}°",
             f"sea state {spec.weather.sea_state}, wind from {spec.weather.wind_from_deg:.0f}°",
             f"σp {spec.sensors.sigma_position:.2f} m, σh {spec.sensors.sigma_heading_deg:.2f}°",
             f"ego {ego.speed / KNOT:.1f} kn; arrows: {scale:g} s"]
    if m.channel_width:
        notes.append(f"channel ≥ {m.channel_width:.0f} m")
    notes += [f"{e.kind}" + (f" (vessel {e.vessel})" if hasattr(e, "vessel") else "") for e in spec.events]
    ax.text(1.02, 0.0, "\n".join(notes), transform=ax.transAxes, fontsize=7, va="bottom")
    ax.set(xlim=(0.0, w), ylim=(0.0, h), xlabel="east [m]", ylabel="north [m]", aspect="equal",
           title=f"{spec.distribution}[{spec.index}] seed {spec.seed}: tier {spec.tier}, "
                 f"{len(spec.traffic)} vessels")
    path = Path(path)
    fig.savefig(path)
    return path
