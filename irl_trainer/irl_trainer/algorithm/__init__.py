"""The IRL-RL algorithm: the rounds (rounds.py) and how a round collects states (collectors.py)."""
