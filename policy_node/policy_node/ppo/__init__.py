"""PPO for a swarm sharing one actor: config, networks, rollout maths, update, checkpoints."""
