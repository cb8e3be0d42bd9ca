"""COLREGs: closest point of approach, encounter classification and per-encounter compliance.

Conventions (see :mod:`usv_mj.frames`): positions ``[north, east]`` (m), velocities ``[v_north, v_east]``
(m/s), headings and courses in rad clockwise from north, relative bearings in rad clockwise from the bow
(starboard positive) in [-pi, pi). Everything is numpy over leading batch axes, typically own ship ``(B, 1, ...)``
against targets ``(B, N, ...)``.

* :func:`cpa` and :func:`is_closing` (from :mod:`usv_mj.geometry`: negative ``tcpa`` for opening targets,
  ``tcpa = inf`` and ``dcpa = range`` without relative motion); :mod:`~usv_mj.colregs.geometry`:
  :func:`relative_bearing`, :func:`true_bearing`, :func:`target_range`.
* :mod:`~usv_mj.colregs.encounter`: :class:`Encounter` codes, :func:`classify_encounter` (Rules 7, 13-15, 17)
  and :class:`EncounterTracker`, which holds an encounter until the vessels are past and clear.
* :mod:`~usv_mj.colregs.compliance`: :func:`evaluate_compliance` / :func:`check_compliance` (Rules 8, 13-17)
  and :func:`colregs_compliance_rate` (CCR with a Wilson interval).
* :mod:`~usv_mj.colregs.recorder`: :class:`ComplianceRecorder`, which the episode runner feeds every step.
* :class:`ColregsConfig`: every threshold, validated on construction.
"""

from usv_mj.colregs.compliance import (
    ComplianceArrays,
    ComplianceResult,
    Verdict,
    check_compliance,
    colregs_compliance_rate,
    evaluate_compliance,
)
from usv_mj.colregs.config import ColregsConfig
from usv_mj.colregs.encounter import (
    CONVERSE_ENCOUNTER,
    ENCOUNTER_NAMES,
    Encounter,
    EncounterTracker,
    classify_encounter,
    encounter_geometry,
    encounter_name,
    past_and_clear,
    risk_of_collision,
)
from usv_mj.colregs.geometry import relative_bearing, target_range, true_bearing
from usv_mj.colregs.recorder import ComplianceRecorder, EncounterRecord
from usv_mj.geometry import cpa, is_closing

__all__ = [
    "CONVERSE_ENCOUNTER",
    "ENCOUNTER_NAMES",
    "ColregsConfig",
    "ComplianceArrays",
    "ComplianceRecorder",
    "ComplianceResult",
    "Encounter",
    "EncounterRecord",
    "EncounterTracker",
    "Verdict",
    "check_compliance",
    "classify_encounter",
    "colregs_compliance_rate",
    "cpa",
    "encounter_geometry",
    "encounter_name",
    "evaluate_compliance",
    "is_closing",
    "past_and_clear",
    "relative_bearing",
    "risk_of_collision",
    "target_range",
    "true_bearing",
]
