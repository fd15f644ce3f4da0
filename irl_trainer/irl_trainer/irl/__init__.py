"""IRL-RL loop helpers: learned-reward env wrapper, rollouts, scripted controllers, data path."""
