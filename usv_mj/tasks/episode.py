"""Episode records: what one episode of one sim leaves behind, for metrics, videos and logs.

Rendering and logging work from recorded states (never during the rollout), so a video can be re-made
from a saved episode. A record is saved as one ``.npz`` file of arrays plus a JSON ``meta`` entry.

Arrays (T recorded control steps, V vessel slots with slot 0 the ego, N TRG entities):

* ``t`` (T,) s; ``eta`` (T, V, 3) true [north m, east m, psi rad clockwise from north];
  ``speed`` (T, V) m/s over ground; ``active`` (T, V) bool (a vessel slot in the scene);
* ``action`` (T, 2) the ego's applied [δ, τ]; ``proposal`` (T, 2) what the policy proposed (equal to
  ``action`` without a shield);
* ``encounter`` (T, V) int8 COLREGs codes from the ego's view (usv_mj.colregs.Encounter);
* ``trg_positions`` (T, N, 2) [north, east] of each TRG entity, ``trg_adjacency`` (T, N, N) bool,
  ``trg_valid`` (T, N) bool;
* ``shield_active`` (T,) bool, ``barrier_radius`` (T, K) m and ``barrier_centre`` (T, K, 2) of the
  barriers the shield enforced (empty K = 0 without a shield);
* ``waypoints`` (M, 2) and ``waypoint_index`` (T,) int; ``circles`` (C, 3) [north, east, radius].

``meta`` (JSON): vessel class names, lengths and beams per slot, polygons (lists of [north, east]), map size,
the scenario (its dict), the episode's domain draws, seeds, metrics and the outcome, and ``events``: what happened
to the traffic, e.g. ``{"kind": "traffic_grounding", "t": s, "vessel": slot, "position": [north, east]}`` for a
traffic vessel that ran aground (it stops; the metrics count them as ``traffic_groundings``).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from usv_mj.runs import to_jsonable

ARRAY_FIELDS = ("t", "eta", "speed", "active", "action", "proposal", "encounter", "trg_positions",
                "trg_adjacency", "trg_valid", "shield_active", "barrier_radius", "barrier_centre", "waypoints",
                "waypoint_index", "circles")


@dataclasses.dataclass
class EpisodeRecord:
    t: np.ndarray
    eta: np.ndarray
    speed: np.ndarray
    active: np.ndarray
    action: np.ndarray
    proposal: np.ndarray
    encounter: np.ndarray
    trg_positions: np.ndarray
    trg_adjacency: np.ndarray
    trg_valid: np.ndarray
    shield_active: np.ndarray
    barrier_radius: np.ndarray
    barrier_centre: np.ndarray
    waypoints: np.ndarray
    waypoint_index: np.ndarray
    circles: np.ndarray
    meta: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        steps = len(self.t)
        for name in ARRAY_FIELDS:
            value = np.asarray(getattr(self, name))
            setattr(self, name, value)
            if name not in ("waypoints", "circles") and len(value) != steps:
                raise ValueError(f"EpisodeRecord.{name} has {len(value)} rows, expected {steps} (one per step of t)")
        if self.eta.ndim != 3 or self.eta.shape[-1] != 3:
            raise ValueError(f"EpisodeRecord.eta must be (T, V, 3), got {self.eta.shape}")

    @property
    def num_steps(self) -> int:
        return len(self.t)

    @property
    def num_vessels(self) -> int:
        return self.eta.shape[1]

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(".npz")
        arrays = {name: getattr(self, name) for name in ARRAY_FIELDS}
        np.savez_compressed(path, meta=np.array(json.dumps(to_jsonable(self.meta))), **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path) -> EpisodeRecord:
        path = Path(path)
        if not path.exists():
            raise FileNotFoundError(f"no episode file at {path}")
        with np.load(path, allow_pickle=False) as data:
            missing = [name for name in ARRAY_FIELDS if name not in data]
            if missing:
                raise ValueError(f"{path} is not a usv-mj episode: missing {missing}")
            arrays = {name: data[name] for name in ARRAY_FIELDS}
            meta = json.loads(str(data["meta"]))
        return cls(**arrays, meta=meta)
