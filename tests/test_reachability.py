"""The avoidability check of the pursuit stress test classifies constructed cases whose answer is obvious.

* Unavoidable: a ferry (12.4 m/s top speed) pursuing at full speed from 80 m dead ahead of a usv16 (8.7 m/s): it
  arrives within about 4 s, less than the ego needs to stop (crash stop) or to turn out of a 32 m hull's way.
* Avoidable: an Otter (3.1 m/s top speed) 190 m astern: the ego holding its course at full speed opens the range
  at about 5.6 m/s.
"""

from __future__ import annotations

import math

import pytest

from usv_mj.colregs.compliance import wilson_interval
from usv_mj.control.reachability import (
    AvoidabilityConfig,
    Avoidability,
    avoidability,
    avoidability_summary,
    hostile_only,
)
from usv_mj.scenarios import EgoSpec, MapSpec, ScenarioSpec, TrafficSpec
from usv_mj.scenarios.events import CurrentSurge, SuddenSwerve

TASK = "edge_case_pursuit"


def scenario(*traffic: TrafficSpec, events=()) -> ScenarioSpec:
    ego = EgoSpec(vessel="usv16", start=(200.0, 500.0), heading=0.0, speed=6.0, goal=(980.0, 500.0))
    return ScenarioSpec(static_map=MapSpec(), ego=ego, reference_path=((200.0, 500.0), (980.0, 500.0)),
                        traffic=tuple(traffic), events=tuple(events))


FERRY_AHEAD = TrafficSpec(vessel="ferry", position=(280.0, 500.0), heading=math.pi, speed=12.0, behaviour="pursuer")
OTTER_ASTERN = TrafficSpec(vessel="otter", position=(10.0, 500.0), heading=0.0, speed=3.0, behaviour="pursuer")
BYSTANDER = TrafficSpec(vessel="workboat", position=(600.0, 900.0), heading=math.pi, speed=5.0)


def test_obvious_cases_are_classified():
    unavoidable, avoidable = avoidability([scenario(FERRY_AHEAD), scenario(OTTER_ASTERN)], TASK,
                                          AvoidabilityConfig(horizon_s=60.0))
    assert not unavoidable.avoidable and unavoidable.hostile == 1 and not unavoidable.escapes
    assert set(unavoidable.outcomes.values()) <= {"collision", "out_of_bounds"}
    assert avoidable.avoidable and "hold" in avoidable.escapes


def test_a_scenario_without_hostile_vessels_is_avoidable_without_a_replay():
    (verdict,) = avoidability([scenario(BYSTANDER)], TASK)
    assert verdict == Avoidability(True, 0, {})


def test_hostile_only_keeps_the_hostile_vessels_and_reindexes_their_events():
    events = (SuddenSwerve(vessel=0, time_s=5.0, speed=5.0), SuddenSwerve(vessel=1, time_s=6.0, speed=12.0),
              CurrentSurge(time_s=1.0, duration_s=2.0, speed=1.0, direction_deg=90.0))
    reduced = hostile_only(scenario(BYSTANDER, FERRY_AHEAD, events=events), ("pursuer",))
    assert reduced.traffic == (FERRY_AHEAD,)
    assert reduced.events == (SuddenSwerve(vessel=0, time_s=6.0, speed=12.0), events[2])
    assert hostile_only(scenario(BYSTANDER), ("pursuer",)) is None


def test_summary_splits_the_collision_rate():
    verdicts = [Avoidability(True, 1, {}), Avoidability(True, 0, {}), Avoidability(False, 1, {}),
                Avoidability(False, 2, {})]
    split = avoidability_summary([True, False, True, True], verdicts)
    assert (split["avoidable_episodes"], split["unavoidable_episodes"]) == (2, 2)
    assert (split["collisions_avoidable"], split["collisions_unavoidable"]) == (1, 2)
    assert split["collision_rate_avoidable"] == 0.5 and split["collision_rate_unavoidable"] == 1.0
    assert split["collision_rate_avoidable_ci95"] == list(wilson_interval(1, 2))
    with pytest.raises(ValueError, match="2 episodes but 4 verdicts"):
        avoidability_summary([True, False], verdicts)


@pytest.mark.parametrize(("kwargs", "match"), [
    (dict(backups=("hold", "teleport")), r"AvoidabilityConfig\.backups"),
    (dict(horizon_s=0.0), r"AvoidabilityConfig\.horizon_s"),
    (dict(evade_turn_deg=0.0), r"AvoidabilityConfig\.evade_turn_deg"),
])
def test_config_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        AvoidabilityConfig(**kwargs)
