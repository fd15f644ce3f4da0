"""Demonstration data: trajectory types, the contract-bag loader, and the rollout bag writer."""
from .loader import (BagAccount, Demonstrations, LoaderError, RobotAccount, load_bag,
                     load_bags, load_demonstrations)
from .rollout_bag import write_contract_bag, write_rollout_bag
from .types import Arena, Trajectory, TrajectorySet

__all__ = ["Arena", "BagAccount", "Demonstrations", "LoaderError", "RobotAccount",
           "Trajectory", "TrajectorySet", "load_bag", "load_bags",
           "load_demonstrations", "write_contract_bag", "write_rollout_bag"]
