"""Why the ego collides in the edge-case suite: every collision of a seeded run, classified (JSON on stdout).

    python bench/edge_case_analysis.py --episodes 100 --seed 0 --num-envs 50 --time-limit 250 --shield on

Runs the same episodes as ``usv-mj evaluate --suite edge_cases --controller baseline`` (the same runner,
:func:`usv_mj.control.episodes.run_episodes`, whose per-step hook reads the state *at* the collision before the sim
is reset). For each collision it reports:

* ``cause``: ``"static"`` (circle, polygon or coastline; ``ghost_occluder`` when it was the circle hiding a ghost
  vessel) or ``"vessel"``;
* ``event``: the scenario's edge case (sudden_swerve, ghost_vessel, current_surge, sensor_dropout), whether the
  vessel hit is the event's vessel, and the time since the event (swerve, appearance) or whether the surge or the
  dropout was on;
* for vessels: the archetype (the swerve vessel keeps its ``aggressive`` one), ``hostile_phase`` (``idle``,
  ``active``: swerving or closing, ``done``: back on its route; :mod:`usv_mj.traffic.hostile`), class, speed over
  ground and calm-water top speed of both, the other's relative bearing from the ego's bow and the ego's bearing
  from the other's bow, and who did the closing (the components of each one's velocity along the line of sight);
  ``geometry``: ``struck_astern_abeam`` (the other closed more, from abaft 60 deg off the bow), ``struck_ahead``
  (the other closed more, from ahead) or ``ego_drove_into``; ``faster_pursuer``: a pursuer faster (top speed) than
  the ego, from astern or abeam;
* the shield in the ``--history`` seconds before: decisions modified, relaxed/emergency (infeasible), and
  Algorithm 2's risk emergency; the ego's mean and minimum speed over the same window.

Aggregates by cause, event, archetype and geometry come first in the JSON, then (``--details``) every collision.
"""

from __future__ import annotations

import argparse
import collections
import json
import math
import pathlib
import sys
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

from usv_mj.control.controllers import make_controller  # noqa: E402
from usv_mj.control.deployment import DeploymentConfig  # noqa: E402
from usv_mj.control.episodes import run_episodes  # noqa: E402
from usv_mj.shield import VesselShieldConfig  # noqa: E402
from usv_mj.scenarios.events import CurrentSurge, GhostVessel, SensorDropout, SuddenSwerve  # noqa: E402
from usv_mj.tasks import MaritimeEnv, task_config  # noqa: E402
from usv_mj.geometry import ground_velocity  # noqa: E402
from usv_mj.tasks.geometry import circle_clearance, hull_polygon_clearance, hulls_overlap  # noqa: E402
from usv_mj.traffic import ARCHETYPE_NAMES, hull_max_speed  # noqa: E402


def _bearing(frm: np.ndarray, heading: float, to: np.ndarray) -> float:
    """Relative bearing (deg, (-180, 180], + to starboard) of ``to`` from a vessel at ``frm`` heading ``heading``."""
    d = to - frm
    return float(math.degrees(math.remainder(math.atan2(d[1], d[0]) - heading, 2 * math.pi)))


def _event_info(scenario, t: float, slot: int | None) -> dict:
    out = {"event": None}
    for ev in scenario.events:
        if isinstance(ev, SuddenSwerve):
            out = {"event": "sudden_swerve", "event_vessel": slot == ev.vessel + 1, "since_event_s": t - ev.time_s}
        elif isinstance(ev, GhostVessel):
            out = {"event": "ghost_vessel", "event_vessel": slot == ev.vessel + 1,
                   "since_event_s": t - ev.appear_time_s, "occluder": ev.occluder}
        elif isinstance(ev, CurrentSurge):
            out = {"event": "current_surge", "event_on": ev.time_s <= t < ev.time_s + ev.duration_s,
                   "since_event_s": t - ev.time_s}
        elif isinstance(ev, SensorDropout):
            out = {"event": "sensor_dropout", "event_on": ev.time_s <= t < ev.time_s + ev.duration_s,
                   "since_event_s": t - ev.time_s}
    return out


def classify(env: MaritimeEnv, i: int, scenario, history: dict) -> dict:
    """The collision of sim ``i`` at its current (final) state."""
    world, scene = env.world, env.scene
    eta, nu = world.eta()[i], world.nu()[i]
    vel = ground_velocity(eta, nu)
    t = float(world.time[i])
    top = hull_max_speed(world.hull)[i]
    ego = eta[0]
    L, Bm = scene.length[i], scene.beam[i]
    circ = circle_clearance(ego[None, :2], ego[None, 2], L[:1], Bm[:1], scene.circles[i:i + 1],
                            scene.circle_valid[i:i + 1])[0]
    poly, _ = hull_polygon_clearance(ego[None, :2], ego[None, 2], L[:1], Bm[:1], scene.polygons[i:i + 1],
                                     scene.polygon_counts[i:i + 1], (scene.polygon_centre[i:i + 1],
                                                                      scene.polygon_radius[i:i + 1]), reach=1e4)
    poly = poly[0]
    active = scene.active[i, 1:]
    overlap = np.array([bool(active[j - 1]) and bool(hulls_overlap(ego[:2], ego[2], L[0], Bm[0], eta[j, :2], eta[j, 2],
                                                                    L[j], Bm[j])) for j in range(1, eta.shape[0])])
    rec = {"env": i, "episode": int(env.episode[i]), "scenario_index": scenario.index, "time_s": round(t, 1),
           "ego_speed": float(np.linalg.norm(vel[0])), "ego_top_speed": float(top[0]),
           "ego_class": scenario.ego.vessel, **history}
    if overlap.any():
        j = 1 + int(np.flatnonzero(overlap)[0])
        los = eta[j, :2] - ego[:2]
        los = los / max(np.linalg.norm(los), 1e-9)
        ego_close, other_close = float(vel[0] @ los), float(-vel[j] @ los)
        brg = _bearing(ego[:2], ego[2], eta[j, :2])
        aspect = _bearing(eta[j, :2], eta[j, 2], ego[:2])
        arche = ARCHETYPE_NAMES[int(env.traffic.behavior.archetype[i, j])]
        phase = ("idle", "active", "done")[int(env.traffic.behavior.hostile.phase[i, j])]
        if other_close > ego_close:
            geometry = "struck_astern_abeam" if abs(brg) > 60.0 else "struck_ahead"
        else:
            geometry = "ego_drove_into"
        rec.update({"cause": "vessel", "slot": j, "other_class": scenario.traffic[j - 1].vessel,
                    "other_archetype": arche, "scenario_archetype": scenario.traffic[j - 1].behaviour,
                    "hostile_phase": phase,
                    "other_speed": float(np.linalg.norm(vel[j])), "other_top_speed": float(top[j]),
                    "bearing_deg": round(brg, 1), "aspect_deg": round(aspect, 1),
                    "ego_closing": round(ego_close, 2), "other_closing": round(other_close, 2), "geometry": geometry,
                    "faster_pursuer": bool(arche == "pursuer" and top[j] > top[0] and abs(brg) > 60.0
                                           and other_close > ego_close)})
        rec.update(_event_info(scenario, t, j))
    else:
        c_min = float(circ.min(initial=np.inf))
        kind = "circle" if c_min <= float(poly.min(initial=np.inf)) else "polygon"
        rec.update({"cause": "static", "obstacle": kind})
        rec.update(_event_info(scenario, t, None))
        if kind == "circle" and rec.get("event") == "ghost_vessel":
            rec["obstacle"] = "ghost_occluder" if int(np.argmin(circ)) == rec["occluder"] else "circle"
    return rec


def run(episodes: int, seed: int, num_envs: int, time_limit: float | None, shield: bool, horizon_s: float,
        shield_config: dict | None = None, task: str = "edge_case") -> dict:
    """The episodes of ``usv-mj evaluate --suite edge_cases`` (same runner), and every collision classified at its
    final state by the runner's per-step hook (called before the finished sims are reset)."""
    overrides = {} if time_limit is None else {"time_limit_s": time_limit}
    shield_overrides = {k: tuple(v) if isinstance(v, list) else v for k, v in (shield_config or {}).items()}
    config = DeploymentConfig(shield=shield, shield_config=VesselShieldConfig(**shield_overrides))
    H = max(1, int(round(horizon_s / task_config(task, **overrides).physics.control_timestep)))
    ring: dict[str, np.ndarray] = {}
    filled, clock, collisions = [None], [0], []

    def on_step(deployment, result, ended) -> None:
        env, last, k = deployment.env, deployment.last, clock[0] % H
        if not ring:
            ring.update({key: np.zeros((H, env.num_envs), dt) for key, dt in (
                ("modified", bool), ("infeasible", bool), ("risk_emergency", bool), ("speed", float))})
            filled[0] = np.zeros(env.num_envs, np.int64)
        info = last["shield"]
        if info is not None:
            ring["modified"][k], ring["infeasible"][k] = info.modified, info.relaxed | info.emergency
        ring["risk_emergency"][k] = last["emergency"]
        ring["speed"][k] = np.linalg.norm(ground_velocity(env.world.eta()[:, 0], env.world.nu()[:, 0]), axis=-1)
        filled[0] += 1
        for ep in ended:
            if ep["collision"]:
                i = ep["env"]
                n = int(min(filled[0][i], H))
                idx = [(clock[0] - q) % H for q in range(n)]
                hist = {"shield_modified": int(ring["modified"][idx, i].sum()),
                        "shield_infeasible": int(ring["infeasible"][idx, i].sum()),
                        "risk_emergency": int(ring["risk_emergency"][idx, i].sum()), "window_decisions": n,
                        "ego_speed_mean": float(ring["speed"][idx, i].mean()),
                        "ego_speed_min": float(ring["speed"][idx, i].min())}
                collisions.append(classify(env, i, env.scenarios[i], hist))
        for ep in result.episodes:  # these sims start a new episode: their window restarts
            filled[0][ep["env"]] = 0
        clock[0] += 1

    started = time.perf_counter()
    episodes_out = run_episodes(task, episodes, seed, make_controller("baseline"), num_envs=num_envs,
                                config=config, on_step=on_step, **overrides)
    collisions.sort(key=lambda c: c["episode"])
    return {"episodes": episodes_out, "collisions": collisions, "seconds": time.perf_counter() - started}


def _count(rows, key) -> dict:
    return dict(collections.Counter(str(r.get(key)) for r in rows).most_common())


def summarize(out: dict, shield: bool) -> dict:
    eps, col = out["episodes"], out["collisions"]
    dist = np.array([e["min_distance"] for e in eps])
    decisions = sum(e.get("decisions", 0.0) for e in eps)
    vessel = [c for c in col if c["cause"] == "vessel"]
    static = [c for c in col if c["cause"] == "static"]
    by_event = {}
    for name in ("sudden_swerve", "ghost_vessel", "current_surge", "sensor_dropout"):
        n_ep = sum(1 for e in eps if (e["scenario_index"] % 4) == ("sudden_swerve", "ghost_vessel", "current_surge",
                                                                    "sensor_dropout").index(name))
        rows = [c for c in col if c.get("event") == name]
        by_event[name] = {"episodes": n_ep, "collisions": len(rows),
                          "vessel": sum(r["cause"] == "vessel" for r in rows),
                          "static": sum(r["cause"] == "static" for r in rows),
                          "with_event_vessel": sum(bool(r.get("event_vessel")) for r in rows),
                          "during_event": sum(bool(r.get("event_on")) for r in rows)}
    return {
        "shield": "on" if shield else "off", "episodes": len(eps), "collisions": len(col),
        "collision_rate": len(col) / max(len(eps), 1),
        "outcomes": dict(collections.Counter(e["outcome"] for e in eps)),
        "min_distance": {"mean": float(dist.mean()), "median": float(np.median(dist)),
                         "p05": float(np.percentile(dist, 5)), "min": float(dist.min())},
        "decisions": int(decisions),
        "intervention_rate": sum(e.get("shield_interventions", 0.0) for e in eps) / decisions if decisions else 0.0,
        "infeasible_count": int(sum(e.get("shield_infeasible", 0.0) for e in eps)),
        "emergency_steps": int(sum(e.get("emergency_steps", 0.0) for e in eps)),
        "cause": {"vessel": len(vessel), "static": len(static)},
        "static_obstacle": _count(static, "obstacle"),
        "by_event": by_event,
        "vessel_archetype": _count(vessel, "other_archetype"),
        "vessel_hostile_phase": _count(vessel, "hostile_phase"),
        "vessel_class": _count(vessel, "other_class"),
        "vessel_geometry": _count(vessel, "geometry"),
        "faster_pursuer": sum(r["faster_pursuer"] for r in vessel),
        "other_faster_than_ego_top": sum(r["other_top_speed"] > r["ego_top_speed"] for r in vessel),
        "other_speed_mean": float(np.mean([r["other_speed"] for r in vessel])) if vessel else math.nan,
        "ego_speed_at_collision_mean": float(np.mean([r["ego_speed"] for r in col])) if col else math.nan,
        "ego_nearly_stopped": sum(r["ego_speed"] < 1.0 for r in col),
        "shield_active_before": sum(r["shield_modified"] > 0 for r in col),
        "shield_infeasible_before": sum(r["shield_infeasible"] > 0 for r in col),
        "risk_emergency_before": sum(r["risk_emergency"] > 0 for r in col),
        "seconds": out["seconds"],
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", default="edge_case", help="task whose collisions to classify (default edge_case)")
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--num-envs", type=int, default=50)
    ap.add_argument("--time-limit", type=float, default=250.0)
    ap.add_argument("--shield", choices=("on", "off"), default="on")
    ap.add_argument("--history", type=float, default=10.0, help="window before a collision (s, default 10)")
    ap.add_argument("--details", action="store_true", help="also list every collision")
    ap.add_argument("--shield-config", type=json.loads, default={},
                    help='VesselShieldConfig overrides as JSON, e.g. \'{"barrier": "hocbf"}\'')
    ap.add_argument("--out", type=pathlib.Path, help="also write the full result (summary, collisions) here")
    args = ap.parse_args(argv)
    out = run(args.episodes, args.seed, args.num_envs, args.time_limit, args.shield == "on", args.history,
              args.shield_config, args.task)
    report = {**summarize(out, args.shield == "on"), "shield_config": args.shield_config}
    full = {**report, "collision_list": out["collisions"]}
    if args.out:
        args.out.write_text(json.dumps(full, indent=1, default=float))
    print(json.dumps(full if args.details else report, indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
