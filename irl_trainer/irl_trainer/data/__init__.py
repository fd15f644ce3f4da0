"""Demonstration data: trajectory types, the contract-bag loader, and the rollout bag writer."""
from .loader import LoaderError, LoadReport, load_bag, load_bags
from .rollout_bag import write_contract_bag, write_rollout_bag
from .types import Arena, RobotEpisode, Trajectory, TrajectorySet

__all__ = ["Arena", "LoadReport", "LoaderError", "RobotEpisode", "Trajectory", "TrajectorySet",
           "load_bag", "load_bags", "write_contract_bag", "write_rollout_bag"]
