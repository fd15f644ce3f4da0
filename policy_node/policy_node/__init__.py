"""PPO for E-puck swarms (shared actor, batched rollouts, checkpoints, evaluation) and the policy_node ROS 2 node that runs one robot's actor."""

__version__ = "0.1.0"
