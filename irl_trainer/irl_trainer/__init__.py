"""Deep inverse RL from rosbag2 MCAP demonstrations: bag I/O, recorder_node, data loader, features, reward network, IRL-RL loop, trainer_node, metrics and reports."""

__version__ = "0.1.0"
