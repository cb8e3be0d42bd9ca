"""CBF-QP safety shield (paper §3.6): HOCBF barriers, the ProxSuite QP filter and its batched form."""

from usv_mj.shield.barriers import (
    barrier_value,
    hocbf_constraints,
    nearest_point_on_polygon,
    points_in_polygon,
    relative_state,
)
from usv_mj.shield.batched import BatchedShield, BatchIntervention
from usv_mj.shield.qp import STATUSES, CBFShield, Intervention, ShieldConfig
from usv_mj.shield.vessel import VesselShield, VesselShieldConfig, VesselShieldInfo

__all__ = ["STATUSES", "BatchIntervention", "BatchedShield", "CBFShield", "Intervention", "ShieldConfig",
           "VesselShield", "VesselShieldConfig", "VesselShieldInfo", "barrier_value", "hocbf_constraints",
           "nearest_point_on_polygon", "points_in_polygon", "relative_state"]
