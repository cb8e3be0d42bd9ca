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
  with self-loops on empty slots (:func:`usv_mj.trg.attention_adjacency`), the graph-gated attention mask of §3.4.2.
* ``z_dyn`` (B, 8): the dynamics vector of §3.5.2: log of the ego's domain-randomisation factors (mass,
  inertia, added mass, damping, thrust gain, actuator lag; 0 without randomisation), its length / 16 m and top
  speed / 10 m/s.

Every value is the ego's *perceived* one (sensor noise, latency, dropouts, hidden vessels).
"""

from __future__ import annotations

import numpy as np

from usv_mj.colregs import cpa
from usv_mj.randomization import RandomizationConfig
from usv_mj.tasks.geometry import to_body
from usv_mj.traffic import hull_max_speed

ENTITY_FEATURES = 16
EGO_FEATURES, TASK_FEATURES, ZDYN_FEATURES = 9, 6, 8


def encode(perception, trg, adjacency: np.ndarray, env, encounter: np.ndarray) -> dict[str, np.ndarray]:
    """Observation arrays of every sim (module docstring); ``env`` is the :class:`MaritimeEnv`."""
    world, scene = env.world, env.scene
    b = env.num_envs
    rows = np.arange(b)
    ego_eta, ego_nu = perception.ego_eta, perception.ego_nu
    top_speed = hull_max_speed(world.hull)[:, 0]
    shaft = world.shaft_speed()[:, 0] / world.hull.n_max[:, :1]
    ego = np.concatenate([ego_nu[:, :2] / top_speed[:, None], ego_nu[:, 2:3] / np.deg2rad(10.0),
                          np.sin(ego_eta[:, 2:3]), np.cos(ego_eta[:, 2:3]), shaft, env._previous_action], axis=1)

    waypoint = scene.waypoints[rows, env._waypoint]
    previous = np.where((env._waypoint > 0)[:, None], scene.waypoints[rows, np.maximum(env._waypoint - 1, 0)],
                        scene.start_eta[:, 0, :2])
    offset = waypoint - ego_eta[:, :2]
    distance = np.linalg.norm(offset, axis=1)
    bearing = np.arctan2(offset[:, 1], offset[:, 0]) - ego_eta[:, 2]
    leg = waypoint - previous
    leg_length = np.maximum(np.linalg.norm(leg, axis=1), 1e-6)
    cross = (leg[:, 0] * (ego_eta[:, 1] - previous[:, 1]) - leg[:, 1] * (ego_eta[:, 0] - previous[:, 0])) / leg_length
    goal = scene.waypoints[rows, scene.num_waypoints - 1]
    task = np.stack([np.minimum(distance / 1000.0, 2.0), np.sin(bearing), np.cos(bearing),
                     np.clip(cross / 100.0, -2.0, 2.0), env._waypoint / np.maximum(scene.num_waypoints - 1, 1),
                     np.minimum(np.linalg.norm(goal - ego_eta[:, :2], axis=1) / 1000.0, 2.0)], axis=1)

    ego_velocity = perception.ego_velocity
    positions = np.concatenate([ego_eta[:, None, :2], perception.vessel_eta[..., :2], perception.obstacle_centre], 1)
    velocities = np.concatenate([ego_velocity[:, None], perception.vessel_velocity,
                                 np.zeros(perception.obstacle_centre.shape)], 1)
    valid = trg.valid
    n_t, n_s = perception.vessel_eta.shape[1], perception.obstacle_centre.shape[1]
    rel_position = to_body(positions - ego_eta[:, None, :2], ego_eta[:, None, 2]) / 1000.0
    rel_velocity = to_body(velocities - ego_velocity[:, None], ego_eta[:, None, 2]) / top_speed[:, None, None]
    size = np.concatenate([scene.length[:, :1], scene.length[:, 1:], 2.0 * perception.obstacle_radius], 1) / 100.0
    kind = np.zeros((b, 1 + n_t + n_s, 3))
    kind[:, 0, 0], kind[:, 1:1 + n_t, 1], kind[:, 1 + n_t:, 2] = 1.0, 1.0, 1.0
    tcpa, dcpa = cpa(ego_eta[:, None, :2], ego_velocity[:, None], positions, velocities)
    dcpa = np.maximum(dcpa - np.concatenate([np.zeros((b, 1 + n_t)), perception.obstacle_radius], 1), 0.0)
    tcpa_feature = np.where(np.isfinite(tcpa) & (tcpa > 0), np.clip(tcpa / 120.0, -1.0, 1.0), 1.0)
    tcpa_feature[:, 0] = 0.0
    one_hot = np.zeros((b, 1 + n_t + n_s, 6))
    one_hot[:, 1:1 + n_t] = np.eye(6)[encounter]
    entities = np.concatenate([rel_position, rel_velocity, size[..., None], kind, tcpa_feature[..., None],
                               np.minimum(dcpa / 1000.0, 1.0)[..., None], one_hot], axis=-1)
    entities = np.where(valid[..., None], entities, 0.0).astype(np.float32)

    factors = [np.log(world.domain[name][:, 0]) if name in world.domain else np.zeros(b)
               for name in RandomizationConfig.HULL]
    z_dyn = np.stack([*factors, scene.length[:, 0] / 16.0, top_speed / 10.0], axis=1)
    return {"ego": ego.astype(np.float32), "task": task.astype(np.float32), "entities": entities,
            "entity_mask": valid.copy(), "adjacency": adjacency.copy(), "z_dyn": z_dyn.astype(np.float32)}
