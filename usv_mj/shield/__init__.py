"""CBF-QP safety shield (paper §3.6): barriers (position HOCBF, predictive look-ahead), the ProxSuite QP filter
with its fallbacks, its batched form and the vessel shield built from each hull's control-affine model."""

from usv_mj.shield.barriers import (
    barrier_value,
    hocbf_constraints,
    nearest_point_on_polygon,
    points_in_polygon,
    relative_state,
)
from usv_mj.shield.batched import BatchedShield, BatchIntervention
from usv_mj.shield.config import VesselShieldConfig, VesselShieldInfo
from usv_mj.shield.qp import CBFShield
from usv_mj.shield.settings import STATUSES, Intervention, ShieldConfig
from usv_mj.shield.vessel import VesselShield

__all__ = ["STATUSES", "BatchIntervention", "BatchedShield", "CBFShield", "Intervention", "ShieldConfig",
           "VesselShield", "VesselShieldConfig", "VesselShieldInfo", "barrier_value", "hocbf_constraints",
           "nearest_point_on_polygon", "points_in_polygon", "relative_state"]
