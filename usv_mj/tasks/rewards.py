"""Reward terms of paper Table 3, each a small function over the batch returning (B,) arrays.

    r = w1 * r_progress + w2 * r_safety + w3 * r_colregs + w4 * r_smooth   (+ collision, goal)

Table 3 gives the weights (w1 = 0.8, w2 = 2.0, w3 = 2.5, w4 = 0.1), the constants C1 = 1.0 (progress) and
C2 = 0.01 (control) and the collision penalty -1000 with termination; the paper gives no formulas, so these are
ours (each bounded to about [-1, 1] per step, so the weights keep the meaning Table 3 gives them):

* progress: C1 * (d_{t-1} - d_t) / (U_max * dt), the closing speed toward the current waypoint as a fraction
  of the vessel's top speed.
* safety: -max_j clip((D_warn - d_j) / (D_warn - D_safe), 0, 1) over the other vessels and obstacle surfaces:
  0 beyond D_warn, -1 at D_safe or closer.
* colregs: for each ego encounter, the yaw rate's sign judged by the rule: give-way (head-on, crossing give-way)
  rewards a starboard turn and penalises a port turn, clip(r / r_ref, -1, 1); stand-on penalises any port turn,
  -clip(-r / r_ref, 0, 1); overtaking penalises closing within D_warn (Rule 13). Averaged over the encounters.
* smooth: -(||a_t - a_{t-1}||^2 + C2 ||a_t||^2) / 4, so reversing one command from -1 to +1 costs -1.

Every term is also returned separately so it can be logged (``Episode_Reward/<name>``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from usv_mj.colregs import Encounter
from usv_mj.jit import njit
from usv_mj.validation import check_range

_HEAD_ON, _CROSSING_GIVE_WAY, _CROSSING_STAND_ON, _OVERTAKING = (
    int(Encounter.HEAD_ON), int(Encounter.CROSSING_GIVE_WAY), int(Encounter.CROSSING_STAND_ON),
    int(Encounter.OVERTAKING))


@dataclasses.dataclass(frozen=True)
class RewardConfig:
    w_progress: float = 0.8
    w_safety: float = 2.0
    w_colregs: float = 2.5
    w_smooth: float = 0.1
    c_progress: float = 1.0
    c_control: float = 0.01
    collision_penalty: float = -1000.0
    goal_bonus: float = 100.0
    """Reward on reaching the goal (our choice; Table 3 has none)."""
    d_safe: float = 20.0
    """Distance (m, between hull centres or to an obstacle surface) where the safety term reaches -1."""
    d_warn: float = 100.0
    """Distance (m) below which the safety term starts."""
    yaw_rate_ref_deg: float = 3.0
    """Yaw rate (deg/s) that earns the full COLREGs term."""

    def __post_init__(self) -> None:
        owner, inf = "RewardConfig", np.inf
        for field in dataclasses.fields(self):
            check_range(owner, field.name, getattr(self, field.name), -inf, inf)
        for name in ("w_progress", "w_safety", "w_colregs", "w_smooth", "c_progress", "c_control"):
            check_range(owner, name, getattr(self, name), 0, inf)
        check_range(owner, "d_safe", self.d_safe, 0, inf, low_open=True, unit="m")
        check_range(owner, "d_warn", self.d_warn, self.d_safe, inf, low_open=True, unit="m")
        check_range(owner, "yaw_rate_ref_deg", self.yaw_rate_ref_deg, 0, inf, low_open=True, unit="deg/s")


def progress(distance_before: np.ndarray, distance_after: np.ndarray, max_speed: np.ndarray, dt: float,
             config: RewardConfig) -> np.ndarray:
    """C1 * closing speed toward the waypoint / top speed, (B,)."""
    return config.c_progress * (distance_before - distance_after) / (max_speed * dt)


def safety(clearance: np.ndarray, config: RewardConfig) -> np.ndarray:
    """-max_j clip((D_warn - d_j) / (D_warn - D_safe), 0, 1) over clearances (B, K) in m (inf for none)."""
    if clearance.shape[-1] == 0:
        return np.zeros(clearance.shape[:-1])
    danger = np.clip((config.d_warn - clearance) / (config.d_warn - config.d_safe), 0.0, 1.0)
    return -danger.max(axis=-1)


def colregs(encounter: np.ndarray, yaw_rate: np.ndarray, ranges: np.ndarray, config: RewardConfig) -> np.ndarray:
    """Mean per-encounter COLREGs shaping over the ego's encounters (B, V); 0 without encounters.

    Args:
      encounter: the ego's latched codes (B, V).
      yaw_rate: the ego's yaw rate r (rad/s, > 0 to starboard), (B,).
      ranges: ranges to the vessels (m), (B, V).
    """
    encounter, ranges = np.asarray(encounter), np.asarray(ranges, float)
    turn = np.rad2deg(np.asarray(yaw_rate, float)) / config.yaw_rate_ref_deg
    out = np.empty(encounter.shape[0])
    _colregs(encounter, turn, ranges, float(config.d_warn), float(config.d_safe), out)
    return out


@njit
def _colregs(encounter, turn, ranges, d_warn, d_safe, out):
    """:func:`colregs` of every sim into ``out`` (B,): ``turn`` (B,) is r / r_ref, ``ranges`` (B, V) m."""
    for b in range(encounter.shape[0]):
        total, count = 0.0, 0
        for j in range(encounter.shape[1]):
            code = encounter[b, j]
            if code == _HEAD_ON or code == _CROSSING_GIVE_WAY:  # reward a starboard turn
                total += min(max(turn[b], -1.0), 1.0)
            elif code == _CROSSING_STAND_ON:  # penalise a port turn
                total += -min(max(-turn[b], 0.0), 1.0)
            elif code == _OVERTAKING:  # penalise closing within D_warn
                total += -min(max((d_warn - ranges[b, j]) / (d_warn - d_safe), 0.0), 1.0)
            else:
                continue
            count += 1
        out[b] = total / count if count > 0 else 0.0


def smooth(action: np.ndarray, previous_action: np.ndarray, config: RewardConfig) -> np.ndarray:
    """-(||a_t - a_{t-1}||^2 + C2 ||a_t||^2) / 4, (B,)."""
    change = ((action - previous_action) ** 2).sum(axis=-1)
    effort = (action**2).sum(axis=-1)
    return -(change + config.c_control * effort) / 4.0


def total(terms: dict[str, np.ndarray], collided: np.ndarray, reached: np.ndarray,
          config: RewardConfig) -> np.ndarray:
    """Weighted sum of the terms plus the collision penalty and goal bonus, (B,)."""
    reward = (config.w_progress * terms["progress"] + config.w_safety * terms["safety"]
              + config.w_colregs * terms["colregs"] + config.w_smooth * terms["smooth"])
    return reward + np.where(collided, config.collision_penalty, 0.0) + np.where(reached, config.goal_bonus, 0.0)
