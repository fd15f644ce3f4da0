"""CDR codecs of the contract messages: :mod:`epuck_sim.cdr`, re-exported here.

The codecs live in the simulator package because the ROS nodes (sim_node, policy_node) use
them too, and those may not import irl_trainer (epuck_sim <- policy_node <- irl_trainer).
"""
from __future__ import annotations

from epuck_sim.cdr import *  # noqa: F401,F403
from epuck_sim.cdr import __all__  # noqa: F401
