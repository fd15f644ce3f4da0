"""The IRL-RL algorithm: its configuration (config.py), the rounds (rounds.py) and how a round
collects pi_k's states (collectors.py)."""
