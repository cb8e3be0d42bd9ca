"""Classical controllers: the LOS + COLREGs velocity-obstacle baseline (issue #3 §6), the expert for imitation and
the baseline row of every table.

* :mod:`~usv_mj.control.guidance`: lookahead-based LOS (Fossen 2021, §12.4.2) and the chart :class:`ClearanceMap`.
* :mod:`~usv_mj.control.avoidance`: candidate rollouts, velocity obstacles (Fiorini & Shiller 1998; Kuwata et al.
  2014) and COLREGs preference costs.
* :mod:`~usv_mj.control.baseline`: :class:`BaselineController`, ``controller(env) -> actions (B, 2)``.
* :mod:`~usv_mj.control.episodes`: :func:`run_episodes` and :func:`aggregate` (rates with Wilson intervals).

Example::

    from usv_mj.control import aggregate, run_episodes
    print(aggregate(run_episodes("open_ocean", episodes=100, seed=0, num_envs=50)))
"""

from usv_mj.control.baseline import BaselineController
from usv_mj.control.config import BaselineConfig
from usv_mj.control.episodes import aggregate, run_episodes, wilson_interval
from usv_mj.control.guidance import ClearanceMap, los_course

__all__ = ["BaselineConfig", "BaselineController", "ClearanceMap", "aggregate", "los_course", "run_episodes",
           "wilson_interval"]
