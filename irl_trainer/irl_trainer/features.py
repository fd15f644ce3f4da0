"""Feature extractor of the paper's Table 2 (phi of Eq. 6, the per-robot shift, bins).

The implementation lives in :mod:`policy_node.irl_features`, so that policy nodes compute the
learned reward on a robot with the very functions the offline IRL trains on (the dependency
direction is epuck_sim <- policy_node <- irl_trainer). This module re-exports all of it, so
``from irl_trainer.features import ...`` keeps working.
"""
from __future__ import annotations

from policy_node.irl_features import *  # noqa: F401,F403
from policy_node.irl_features import __all__  # noqa: F401
