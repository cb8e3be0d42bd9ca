"""Classical controllers: the LOS + COLREGs velocity-obstacle baseline, the expert for imitation and the baseline
row of every table; the deployment loop and the episode runner every evaluation goes through.

* :mod:`~usv_mj.control.guidance`: lookahead-based LOS (Fossen 2021, §12.4.2) and the chart :class:`ClearanceMap`.
* :mod:`~usv_mj.control.avoidance`: candidate rollouts, velocity obstacles (Fiorini & Shiller 1998; Kuwata et al.
  2014) and COLREGs preference costs.
* :mod:`~usv_mj.control.baseline`: :class:`BaselineController`, ``controller(env) -> actions (B, 2)``.
* :mod:`~usv_mj.control.deployment`: Algorithm 2's decision (risk, emergency manoeuvre, CBF shield).
* :mod:`~usv_mj.control.episodes`: :func:`run_episodes`, the one runner of a fixed, seeded episode set.
* :mod:`~usv_mj.control.metrics`: :func:`aggregate` (rates with Wilson intervals) and :func:`safety` (Table 11).

Example::

    from usv_mj.control import aggregate, run_episodes
    print(aggregate(run_episodes("open_ocean", episodes=100, seed=0, num_envs=50)))
"""

from usv_mj.control.baseline import BaselineController
from usv_mj.control.config import BaselineConfig
from usv_mj.control.deployment import PLAIN, Deployment, DeploymentConfig
from usv_mj.control.episodes import run_episodes
from usv_mj.control.guidance import ClearanceMap, los_course
from usv_mj.control.metrics import aggregate, safety, wilson_interval

__all__ = ["PLAIN", "BaselineConfig", "BaselineController", "ClearanceMap", "Deployment", "DeploymentConfig",
           "aggregate", "los_course", "run_episodes", "safety", "wilson_interval"]
