"""Per-sim step buffers that turn finished episodes into :class:`~usv_mj.tasks.episode.EpisodeRecord` files."""

from __future__ import annotations

import numpy as np

from usv_mj.tasks.episode import EpisodeRecord


class EpisodeBuffer:
    """The steps of one sim's running episode (appended by MaritimeEnv when ``record=True``)."""

    def __init__(self) -> None:
        self.clear()

    def clear(self) -> None:
        self.steps: list[dict] = []

    def append(self, env, i: int, action, proposal, barriers) -> None:
        world, trg, scene = env.world, env.trg, env.scene
        eta = world.eta()[i]
        velocity = world.ground_velocity()[i]
        perception = env.perception
        positions = np.concatenate([perception.ego_eta[i:i + 1, :2], perception.vessel_eta[i, :, :2],
                                    perception.obstacle_centre[i]], 0)
        active, centre, radius = (False, np.zeros((0, 2)), np.zeros(0)) if barriers is None else barriers
        self.steps.append({
            "t": float(world.time[i]), "eta": eta.copy(), "speed": np.linalg.norm(velocity, axis=-1),
            "active": scene.active[i].copy(), "action": np.asarray(action, float).copy(),
            "proposal": np.asarray(action if proposal is None else proposal, float).copy(),
            "encounter": np.concatenate([[0], env.ego_tracker.state[i]]).astype(np.int8),
            "trg_positions": positions, "trg_adjacency": trg.adjacency[i].copy(), "trg_valid": trg.valid[i].copy(),
            "shield_active": bool(active), "barrier_centre": np.asarray(centre, float), "barrier_radius": np.asarray(radius, float),
            "waypoint_index": int(env._waypoint[i]),
        })

    def finish(self, env, i: int, info: dict) -> EpisodeRecord:
        steps, scene, scenario = self.steps, env.scene, env.scenarios[i]
        k = max((len(s["barrier_radius"]) for s in steps), default=0)

        def column(name, dtype=float):
            return np.array([s[name] for s in steps], dtype=dtype)

        centres = np.zeros((len(steps), k, 2))
        radii = np.zeros((len(steps), k))
        for n, s in enumerate(steps):
            centres[n, :len(s["barrier_radius"])] = s["barrier_centre"]
            radii[n, :len(s["barrier_radius"])] = s["barrier_radius"]
        record = EpisodeRecord(
            t=column("t"), eta=column("eta"), speed=column("speed"), active=column("active", bool),
            action=column("action"), proposal=column("proposal"), encounter=column("encounter", np.int8),
            trg_positions=column("trg_positions"), trg_adjacency=column("trg_adjacency", bool),
            trg_valid=column("trg_valid", bool), shield_active=column("shield_active", bool), barrier_radius=radii,
            barrier_centre=centres, waypoints=scene.waypoints[i, :scene.num_waypoints[i]].copy(),
            waypoint_index=column("waypoint_index", np.int64),
            circles=scene.circles[i, scene.circle_valid[i]].copy(),
            meta={"vessels": [p.name for p in scene.vessels[i]], "lengths": scene.length[i].tolist(),
                  "beams": scene.beam[i].tolist(),
                  "polygons": [list(map(list, p)) for p in scenario.static_map.polygons + scenario.static_map.coastlines],
                  "map_size": list(scenario.static_map.size), "scenario": scenario.to_dict(), "metrics": info,
                  "outcome": info["outcome"], "task": env.config.name, "seed": env.seed,
                  "events": list(env.traffic_events[i])},
        )
        self.clear()
        return record
