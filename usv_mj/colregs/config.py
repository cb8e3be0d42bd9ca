"""COLREGs thresholds, in one frozen dataclass validated when it is built."""

from __future__ import annotations

import dataclasses
import math

from usv_mj.validation import check_range


@dataclasses.dataclass(frozen=True)
class ColregsConfig:
    """Encounter classification, persistence and compliance thresholds (COLREGs Rules 8 and 13-17).

    The defaults are our choices for small USVs at 5-20 kn in a 1 km map (paper Table 4); the paper gives
    only the 60 s TCPA spawning filter (``tcpa_threshold_s`` doubles it).
    """

    head_on_half_width_deg: float = 6.0
    """Half-width (deg) of the "ahead or nearly ahead" sector of Rule 14: head-on when each vessel sees the
    other within this angle of its bow. 6 deg is the 354-006 deg head-on sector of Tam & Bucknall (2010),
    "Collision risk assessment for ships", J. Mar. Sci. Technol. 15:257-270. Allowed (0, 45]."""

    overtaking_sector_deg: float = 112.5
    """Relative bearing (deg) beyond which a vessel is "more than 22.5 deg abaft the beam" (Rule 13(b)):
    90 + 22.5 = 112.5. Allowed (90, 180)."""

    dcpa_threshold_m: float = 100.0
    """Risk of collision (Rule 7) needs ``dcpa`` below this (m). Allowed (0, inf)."""

    tcpa_threshold_s: float = 120.0
    """Risk of collision needs ``0 <= tcpa`` below this (s). 120 s: twice the paper's 60 s spawning filter
    (Table 4), so that a situation is recognised early enough for the early action of Rule 16 (at a 10 m/s
    closing speed, 1.2 km)."""

    detection_range_m: float = 1000.0
    """Targets farther than this (m) are never classified. Allowed (0, inf)."""

    clear_distance_m: float = 150.0
    """A latched encounter is released once the vessels are opening and farther apart than this (m)
    ("past and clear", Rule 8(d)). Allowed (0, inf)."""

    course_tolerance_deg: float = 5.0
    """Course change (deg) still counted as "keeping her course" (Rule 17(a)(i)); a larger port alteration
    fails Rules 14 and 17. Allowed [0, 90)."""

    min_course_change_deg: float = 15.0
    """Smallest starboard alteration (deg) that is "large enough to be readily apparent" (Rule 8(b)) for
    Rules 14 and 16. Allowed (0, 180)."""

    min_speed_reduction: float = 0.5
    """Smallest relative speed reduction (fraction of the speed at encounter start) that counts as the
    apparent action of a give-way vessel (Rules 8(b), 16). Allowed (0, 1]."""

    early_action_time_s: float = 20.0
    """The give-way vessel's apparent action must be reached at least this long (s) before the CPA to be
    "early" (Rule 16). Allowed [0, inf)."""

    overtaking_min_distance_m: float = 50.0
    """An overtaking vessel "keeps out of the way" (Rule 13) if the range never drops below this (m).
    Allowed (0, inf)."""

    def __post_init__(self) -> None:
        inf = math.inf
        check_range("ColregsConfig", "head_on_half_width_deg", self.head_on_half_width_deg, 0, 45,
                    low_open=True, unit="deg")
        check_range("ColregsConfig", "overtaking_sector_deg", self.overtaking_sector_deg, 90, 180,
                    low_open=True, high_open=True, unit="deg")
        for name in ("dcpa_threshold_m", "tcpa_threshold_s", "detection_range_m", "clear_distance_m",
                     "overtaking_min_distance_m"):
            check_range("ColregsConfig", name, getattr(self, name), 0, inf, low_open=True, high_open=True)
        check_range("ColregsConfig", "course_tolerance_deg", self.course_tolerance_deg, 0, 90, high_open=True,
                    unit="deg")
        check_range("ColregsConfig", "min_course_change_deg", self.min_course_change_deg, 0, 180,
                    low_open=True, high_open=True, unit="deg")
        check_range("ColregsConfig", "min_speed_reduction", self.min_speed_reduction, 0, 1, low_open=True)
        check_range("ColregsConfig", "early_action_time_s", self.early_action_time_s, 0, inf, high_open=True,
                    unit="s")
