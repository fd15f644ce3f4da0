"""2D pymunk simulator of E-puck swarms (searching and navigation tasks), batched training env, Gymnasium/PettingZoo APIs, rendering and the sim_node ROS 2 node."""

__version__ = "0.1.0"
