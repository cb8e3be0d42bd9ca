"""The observation of paper §3.4.3 and §3.5.2, as named arrays over the batch.

* ``ego`` (B, 9): u / U, v / U, r / r_ref, sin psi, cos psi, n_port / n_max, n_stbd / n_max, and the previous
  action [δ, τ] (U the ego's top speed, r_ref = 10 deg/s).
* ``task`` (B, 6): distance to the current waypoint / 1 km (clipped at 2), sin and cos of its bearing relative
  to the heading, the cross-track error from the current leg / 100 m (clipped to ±2), the fraction of waypoints
  reached, the distance to the goal / 1 km (clipped at 2).
* ``entities`` (B, N, 16), N = 1 + T + S tokens (ego, traffic slots, obstacle slots): relative position in the
  ego body frame [ahead, starboard] / 1 km, relative velocity in the body frame / U, size (length or obstacle
  diameter) / 100 m, kind one-hot (ego, vessel, obstacle), tcpa / 120 s clipped to [-1, 1] (1 when not
  closing), dcpa / 1 km clipped at 1, the ego-view encounter one-hot (6 codes). Invalid slots are zero.
* ``entity_mask`` (B, N) bool: which tokens hold an entity; ``adjacency`` (B, N, N) bool: the TRG adjacency
  with self-loops on empty slots (:func:`usv_mj.tasks.trg.attention_adjacency`), the graph-gated attention mask of §3.4.2.
* ``z_dyn`` (B, 8): the dynamics vector of §3.5.2: log of the ego's domain-randomisation factors (mass,
  inertia, added mass, damping, thrust gain, actuator lag; 0 without randomisation), its length / 16 m and top
  speed / 10 m/s.

Every value is the ego's *perceived* one (sensor noise, latency, dropouts, hidden vessels). The ``ego``,
``task`` and ``entities`` arrays are each filled by a compiled kernel over the batch (:mod:`usv_mj.jit`).
"""

from __future__ import annotations

import math

import numpy as np

from usv_mj.geometry import RELATIVE_SPEED_EPS, cpa_pair
from usv_mj.jit import njit
from usv_mj.sim.randomization import RandomizationConfig
from usv_mj.traffic import hull_max_speed

ENTITY_FEATURES = 16
EGO_FEATURES, TASK_FEATURES, ZDYN_FEATURES = 9, 6, 8
YAW_RATE_REFERENCE = float(np.deg2rad(10.0))  # rad/s: r_ref of the ego features


def encode(perception, trg, adjacency: np.ndarray, env, encounter: np.ndarray,
           velocities: tuple[np.ndarray, np.ndarray] | None = None) -> dict[str, np.ndarray]:
    """Observation arrays of every sim (module docstring); ``env`` is the :class:`MaritimeEnv`.

    ``velocities``: the perceived ego and vessel velocities over ground (m/s), (B, 2) and (B, T, 2), where the
    caller already has them; by default ``perception.ego_velocity`` and ``perception.vessel_velocity``.
    """
    ego_velocity, vessel_velocity = velocities or (perception.ego_velocity, perception.vessel_velocity)
    world, scene = env.world, env.scene
    b = env.num_envs
    ego_eta, ego_nu = perception.ego_eta, perception.ego_nu
    top_speed = hull_max_speed(world.hull)[:, 0]
    ego, task = np.empty((b, EGO_FEATURES), np.float32), np.empty((b, TASK_FEATURES), np.float32)
    _ego_and_task(ego_eta, ego_nu, top_speed, world.shaft_speed()[:, 0], world.hull.n_max[:, 0],
                  env._previous_action, scene.waypoints, scene.num_waypoints, env._waypoint, scene.start_eta[:, 0],
                  ego, task)

    valid = trg.valid
    entities = np.zeros((b, valid.shape[1], ENTITY_FEATURES), np.float32)
    _entities(ego_eta, ego_velocity, perception.vessel_eta, vessel_velocity, perception.obstacle_centre,
              perception.obstacle_radius, scene.length, top_speed, valid, encounter, entities)

    factors = [np.log(world.domain[name][:, 0]) if name in world.domain else np.zeros(b)
               for name in RandomizationConfig.HULL]
    z_dyn = np.stack([*factors, scene.length[:, 0] / 16.0, top_speed / 10.0], axis=1)
    return {"ego": ego, "task": task, "entities": entities,
            "entity_mask": valid.copy(), "adjacency": adjacency.copy(), "z_dyn": z_dyn.astype(np.float32)}


@njit
def _ego_and_task(ego_eta, ego_nu, top_speed, shaft_speed, max_shaft_speed, previous_action, waypoints,
                  num_waypoints, waypoint, start, ego, task):
    """The ``ego`` (B, 9) and ``task`` (B, 6) features (module docstring) into float32 ``ego`` and ``task``.

    ``ego_eta``, ``ego_nu`` (B, 3); ``top_speed`` (B,) m/s; shaft speeds (B, 2) and their maximum (B,) rad/s;
    ``previous_action`` (B, 2); ``waypoints`` (B, M, 2) m with counts ``num_waypoints`` and the current index
    ``waypoint`` (B,); ``start`` (B, ≥2): the start position, the origin of the first leg.
    """
    for b in range(ego.shape[0]):
        north, east, psi = ego_eta[b, 0], ego_eta[b, 1], ego_eta[b, 2]
        ego[b, 0], ego[b, 1] = ego_nu[b, 0] / top_speed[b], ego_nu[b, 1] / top_speed[b]
        ego[b, 2] = ego_nu[b, 2] / YAW_RATE_REFERENCE
        ego[b, 3], ego[b, 4] = math.sin(psi), math.cos(psi)
        ego[b, 5], ego[b, 6] = shaft_speed[b, 0] / max_shaft_speed[b], shaft_speed[b, 1] / max_shaft_speed[b]
        ego[b, 7], ego[b, 8] = previous_action[b, 0], previous_action[b, 1]
        k, last = waypoint[b], num_waypoints[b] - 1
        to_n, to_e = waypoints[b, k, 0] - north, waypoints[b, k, 1] - east
        from_n, from_e = (waypoints[b, k - 1, 0], waypoints[b, k - 1, 1]) if k > 0 else (start[b, 0], start[b, 1])
        leg_n, leg_e = waypoints[b, k, 0] - from_n, waypoints[b, k, 1] - from_e
        leg_length = max(math.sqrt(leg_n * leg_n + leg_e * leg_e), 1e-6)
        cross = (leg_n * (east - from_e) - leg_e * (north - from_n)) / leg_length
        bearing = math.atan2(to_e, to_n) - psi
        goal_n, goal_e = waypoints[b, last, 0] - north, waypoints[b, last, 1] - east
        task[b, 0] = min(math.sqrt(to_n * to_n + to_e * to_e) / 1000.0, 2.0)
        task[b, 1], task[b, 2] = math.sin(bearing), math.cos(bearing)
        task[b, 3] = min(max(cross / 100.0, -2.0), 2.0)
        task[b, 4] = k / max(last, 1)
        task[b, 5] = min(math.sqrt(goal_n * goal_n + goal_e * goal_e) / 1000.0, 2.0)


@njit
def _entities(ego_eta, ego_velocity, vessel_eta, vessel_velocity, obstacle_centre, obstacle_radius, length,
              top_speed, valid, encounter, out):
    """The ``entities`` features (module docstring) of every sim and valid token into ``out`` (B, N, 16), float32
    zeros.

    Tokens: the ego, the T vessel slots (poses (B, T, 3), velocities (B, T, 2) m/s, encounter codes (B, T)),
    the S obstacle slots (centres (B, S, 2) m, radii (B, S) m). ``length`` (B, 1 + T) m, ``top_speed`` (B,) m/s,
    ``valid`` (B, N). The CPA is that of :func:`usv_mj.colregs.cpa`, its distance to the obstacle surface.
    """
    num_vessels = vessel_eta.shape[1]
    for b in range(out.shape[0]):
        north, east, psi = ego_eta[b, 0], ego_eta[b, 1], ego_eta[b, 2]
        c, s = math.cos(psi), math.sin(psi)
        for k in range(out.shape[1]):
            if not valid[b, k]:
                continue
            radius, kind = 0.0, 0
            if k == 0:
                p_n, p_e, v_n, v_e, size = north, east, ego_velocity[b, 0], ego_velocity[b, 1], length[b, 0]
            elif k <= num_vessels:
                kind, p_n, p_e = 1, vessel_eta[b, k - 1, 0], vessel_eta[b, k - 1, 1]
                v_n, v_e, size = vessel_velocity[b, k - 1, 0], vessel_velocity[b, k - 1, 1], length[b, k]
                out[b, k, 10 + encounter[b, k - 1]] = 1.0
            else:
                kind, radius = 2, obstacle_radius[b, k - 1 - num_vessels]
                p_n, p_e = obstacle_centre[b, k - 1 - num_vessels, 0], obstacle_centre[b, k - 1 - num_vessels, 1]
                v_n, v_e, size = 0.0, 0.0, 2.0 * radius
            r_n, r_e = p_n - north, p_e - east  # relative position and velocity, NED
            w_n, w_e = v_n - ego_velocity[b, 0], v_e - ego_velocity[b, 1]
            out[b, k, 0], out[b, k, 1] = (c * r_n + s * r_e) / 1000.0, (-s * r_n + c * r_e) / 1000.0
            out[b, k, 2], out[b, k, 3] = (c * w_n + s * w_e) / top_speed[b], (-s * w_n + c * w_e) / top_speed[b]
            out[b, k, 4] = size / 100.0
            out[b, k, 5 + kind] = 1.0
            tcpa, dcpa = cpa_pair(r_n, r_e, w_n, w_e, RELATIVE_SPEED_EPS)
            dcpa = max(dcpa - radius, 0.0)
            if k > 0:
                out[b, k, 8] = min(max(tcpa / 120.0, -1.0), 1.0) if 0.0 < tcpa < math.inf else 1.0
            out[b, k, 9] = min(dcpa / 1000.0, 1.0)
