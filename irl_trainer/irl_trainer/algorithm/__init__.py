"""The IRL-RL algorithm: its configuration (config.py) and, beside it, the rounds."""
