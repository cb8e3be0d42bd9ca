"""Benchmark: how often traffic vessels are inside land or a circular obstacle of their own scenario's chart.

For every distribution with a chart (land polygons, coast bands or circles in its first ``--count`` scenarios),
scenarios 0..count-1 of dataset ``--seed`` run as one batch of the distribution's task (``MaritimeEnv`` with
the task's time limit, no auto-reset) until every episode has ended. The ego is a fixed controller that needs
no learning and costs next to nothing, so the traffic is what is measured: the traffic course and speed
autopilot (:class:`usv_mj.traffic.Autopilot`, the ego's own hull) steering at the ego's nominal speed towards
the next waypoint of its reference path (a waypoint counts as reached within the task's waypoint radius).

Counted per step, over the active traffic vessels of the episodes still running (the vessel-steps):

* ``hull_in_land`` / ``hull_in_obstacle``: the hull rectangle overlaps a polygon or coast band / a circle
  (the exact clearances of :mod:`usv_mj.tasks.geometry` below 0, the test the ego's collisions use);
* ``centre_in_land`` / ``centre_in_obstacle``: the hull's centre lies inside one;
* ``groundings``: traffic groundings the episodes report (``traffic_groundings`` of the episode metrics).

Fractions are of the vessel-steps. With ``--list-groundings`` each distribution's result also lists its
groundings (``grounding_list``): scenario index, vessel slot, archetype, time (s), speed through the water
(m/s), position (m), the current in force (speed m/s, direction deg; None without one) and the scenario's
events. Run ``python bench/traffic_chart.py [--count 100] [--seed 0] [--list-groundings]``; prints JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from usv_mj.runs import versions  # noqa: E402
from usv_mj.scenarios import DISTRIBUTIONS, generate  # noqa: E402
from usv_mj.tasks import MaritimeEnv, task_config  # noqa: E402
from usv_mj.tasks.config import BUILTIN_TASKS  # noqa: E402
from usv_mj.geometry import polygon_signed_distances  # noqa: E402
from usv_mj.tasks.geometry import circle_clearance, hull_polygon_clearance  # noqa: E402
from usv_mj.traffic import Autopilot, hull_max_speed  # noqa: E402


def has_chart(scenario) -> bool:
    m = scenario.static_map
    return bool(m.circles or m.polygons or m.coastlines)


def task_of(distribution: str) -> str:
    """The built-in task that plays ``distribution``."""
    return next(t.name for t in BUILTIN_TASKS if t.distribution == distribution)


class WaypointEgo:
    """The fixed ego controller of the module docstring: heading autopilot to the next reference waypoint."""

    def __init__(self, env: MaritimeEnv):
        self.env = env
        hull = env.world.hull
        self.autopilot = Autopilot(hull.length[:, :1], hull_max_speed(hull)[:, :1], dt=env.dt)
        self.speed = np.array([s.ego.speed for s in env.scenarios])[:, None]
        self.index = np.zeros(env.num_envs, np.int64)

    def __call__(self) -> np.ndarray:
        env, scene = self.env, self.env.scene
        eta, nu = env.world.eta()[:, :1], env.world.nu()[:, :1]
        rows = np.arange(env.num_envs)
        for _ in range(2):  # advance past reached waypoints (at most one per step in practice)
            target = scene.waypoints[rows, self.index]
            reached = np.linalg.norm(target - eta[:, 0, :2], axis=-1) < env.config.waypoint_radius_m
            self.index = np.minimum(self.index + reached, scene.num_waypoints - 1)
        target = scene.waypoints[rows, self.index]
        course = np.arctan2(target[:, 1] - eta[:, 0, 1], target[:, 0] - eta[:, 0, 0])[:, None]
        return self.autopilot(eta, nu, course, self.speed)[:, 0]


def inside_counts(env: MaritimeEnv, running: np.ndarray) -> dict[str, int]:
    """Vessel-steps of this step (module docstring) over the active traffic of the ``running`` sims."""
    scene, eta = env.scene, env.world.eta()
    counts = dict.fromkeys(("vessel_steps", "hull_in_land", "hull_in_obstacle", "centre_in_land",
                            "centre_in_obstacle"), 0)
    for j in range(1, env.num_vessels):
        live = running & scene.active[:, j]
        if not live.any():
            continue
        counts["vessel_steps"] += int(live.sum())
        position, heading = eta[:, j, :2], eta[:, j, 2]
        circle = circle_clearance(position, heading, scene.length[:, j], scene.beam[:, j], scene.circles,
                                  scene.circle_valid)
        centre_circle = (np.linalg.norm(position[:, None] - scene.circles[..., :2], axis=-1)
                         - scene.circles[..., 2])
        counts["hull_in_obstacle"] += int((live & (circle.min(1, initial=np.inf) < 0.0)).sum())
        counts["centre_in_obstacle"] += int((live & ((centre_circle < 0.0) & scene.circle_valid).any(1)).sum())
        if scene.polygons.shape[1]:
            land, _ = hull_polygon_clearance(position, heading, scene.length[:, j], scene.beam[:, j], scene.polygons,
                                             scene.polygon_counts)
            centre, _ = polygon_signed_distances(position[:, None], scene.polygons, scene.polygon_counts)
            counts["hull_in_land"] += int((live & (land.min(1) < 0.0)).sum())
            counts["centre_in_land"] += int((live & (centre[:, 0].min(1) < 0.0)).sum())
    return counts


def new_groundings(env: MaritimeEnv, seen: np.ndarray, running: np.ndarray) -> list[dict]:
    """The groundings recorded since the last call (``seen``: events already listed per sim, updated); those
    of sims no longer ``running`` (the traffic sails on after the episode's end) are marked ``after_end``."""
    out = []
    nu = env.world.nu()
    for i, events in enumerate(env.traffic_events):
        for event in events[seen[i]:]:
            if event["kind"] != "traffic_grounding":
                continue
            j, scenario = event["vessel"], env.scenarios[i]
            vessel = scenario.traffic[j - 1]
            speed = np.linalg.norm(nu[i, j, :2])
            current = env.world.current.mean_speed[i]
            out.append({
                "scenario_index": scenario.index, "vessel": j, "archetype": vessel.behaviour,
                "aggressiveness": round(vessel.aggressiveness, 3), "hull": vessel.vessel, "t": round(event["t"], 2),
                "speed": round(float(speed), 3), "position": [round(x, 1) for x in event["position"]],
                "current": None if current == 0.0 else
                [round(float(current), 3), round(float(np.rad2deg(env.world.current.mean_direction[i])), 1)],
                "events": [e.kind for e in scenario.events], "after_end": not bool(running[i]),
            })
        seen[i] = len(events)
    return out


def measure(distribution: str, count: int, seed: int, list_groundings: bool = False) -> dict:
    scenarios = [generate(distribution, i, seed) for i in range(count)]
    config = task_config(task_of(distribution))
    env = MaritimeEnv(config, num_envs=count, seed=seed, scenarios=scenarios, auto_reset=False)
    ego = WaypointEgo(env)
    running = np.ones(count, bool)
    totals: dict[str, int] = {}
    groundings, outcomes, steps = 0, {}, 0
    listed, seen = [], np.zeros(count, np.int64)
    t0 = time.perf_counter()
    while running.any():
        result = env.step(ego())
        steps += 1
        if list_groundings:
            listed += new_groundings(env, seen, running)
        for name, value in inside_counts(env, running).items():
            totals[name] = totals.get(name, 0) + value
        for episode in result.episodes:
            if running[episode["env"]]:
                groundings += int(episode.get("traffic_groundings", 0))
                outcomes[episode["outcome"]] = outcomes.get(episode["outcome"], 0) + 1
        running &= ~(result.terminated | result.truncated)
    steps_total = max(totals["vessel_steps"], 1)
    return {
        "distribution": distribution, "task": config.name, "scenarios": count, "control_steps": steps,
        **totals, "groundings": groundings,
        **{f"{k}_fraction": round(totals[k] / steps_total, 5) for k in
           ("hull_in_land", "hull_in_obstacle", "centre_in_land", "centre_in_obstacle")},
        "ego_outcomes": outcomes, "wall_s": round(time.perf_counter() - t0, 1),
        **({"grounding_list": listed} if list_groundings else {}),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=100, help="scenarios per distribution (default: 100)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--distributions", nargs="+", default=None, choices=list(DISTRIBUTIONS),
                        help="default: every distribution with a chart")
    parser.add_argument("--list-groundings", action="store_true",
                        help="list each grounding (scenario, vessel slot, archetype, time, speed, current)")
    args = parser.parse_args()
    names = args.distributions or [d for d in DISTRIBUTIONS
                                   if any(has_chart(generate(d, i, args.seed)) for i in range(min(args.count, 10)))]
    results = [measure(name, args.count, args.seed, args.list_groundings) for name in names]
    total = {k: sum(r[k] for r in results) for k in ("vessel_steps", "hull_in_land", "hull_in_obstacle",
                                                      "centre_in_land", "centre_in_obstacle", "groundings")}
    print(json.dumps({"results": results, "total": total,
                      "meta": {**versions(), "cpus": os.cpu_count(), "count": args.count, "seed": args.seed}},
                     indent=1))


if __name__ == "__main__":
    main()
