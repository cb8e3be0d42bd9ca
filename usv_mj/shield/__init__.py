"""CBF-QP safety shield (paper §3.6): barriers (position HOCBF, predictive look-ahead), the ProxSuite QP filter
with its fallbacks, its batched form and the vessel shield built from each hull's control-affine model."""

from usv_mj.shield.barriers import (
    barrier_value,
    hocbf_constraints,
    nearest_point_on_polygon,
    points_in_polygon,
    relative_state,
)
from usv_mj.shield.batched import BatchedShield
from usv_mj.shield.qp import CBFShield
from usv_mj.shield.qp_config import ShieldConfig
from usv_mj.shield.records import STATUSES, BatchIntervention, Intervention
from usv_mj.shield.vessel import VesselShield
from usv_mj.shield.vessel_config import VesselShieldConfig

__all__ = ["STATUSES", "BatchIntervention", "BatchedShield", "CBFShield", "Intervention", "ShieldConfig",
           "VesselShield", "VesselShieldConfig", "barrier_value", "hocbf_constraints",
           "nearest_point_on_polygon", "points_in_polygon", "relative_state"]
