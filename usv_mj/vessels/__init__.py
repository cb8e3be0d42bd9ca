"""Vessel classes: typed parameters, the bundled catalogue and actuator allocation."""

from usv_mj.vessels.allocation import action_to_shaft_speeds, propeller_thrust
from usv_mj.vessels.catalog import VESSEL_NAMES, froude_scaled, get_vessel
from usv_mj.vessels.params import VesselParams

__all__ = ["VESSEL_NAMES", "VesselParams", "action_to_shaft_speeds", "froude_scaled", "get_vessel",
           "propeller_thrust"]
