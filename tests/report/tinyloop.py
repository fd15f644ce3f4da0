"""A real IRL run at a tiny budget, for the report tests.

The demonstrations are simulated episodes of the scripted demonstrator written as a contract
bag by the product's writer (irl_trainer.data.write_rollout_bag); the run is
irl_trainer.algorithm.rounds.run_irl itself (format swarm-irl-run/2: metrics.json, reward nets, policies,
learner bags). Nothing is made up: every number the report tests compare comes from the loop.
"""
from __future__ import annotations

from pathlib import Path

from epuck_sim.config import SimConfig
from epuck_sim.tasks import get_task
from irl_trainer.irl import adapters
from irl_trainer.irl.rollouts import collect_episodes
from irl_trainer.algorithm.config import IRLConfig
from irl_trainer.algorithm.rounds import run_irl

#: (task, mode, reward architecture): the navigation run has the linear reward (its weights table);
#: foraging, the task not in the paper, runs the same loop and report with the 5-32-32-1 net
SETTINGS = (("searching", "segmented", "paper_mlp"), ("navigation", "continuous", "linear"),
            ("foraging", "continuous", "mlp_32_32"))
#: the smallest budget that still gives every figure: 2 rounds (the errors tests edit round 1),
#: 180 robot-steps of PPO per round, 2 episodes per collection and evaluation
TINY_BUDGET = dict(rounds=2, robot_steps_per_round=180, ppo_arenas=1, collect_episodes=2, eval_episodes=2,
                   ppo_epochs=2, coverage_per_source=150, epic_samples=8)
DEMO_ROBOTS, DEMO_STEPS, DEMO_EPISODES, DEMO_SEED = 3, 120, 2, 5


def simulate_demos(task: str, episodes: int = DEMO_EPISODES, seed: int = DEMO_SEED):
    """Complete arena episodes of the task's scripted demonstrator, and their SimConfig."""
    sim = SimConfig(task=task, num_robots=DEMO_ROBOTS, num_boxes=4, episode_steps=DEMO_STEPS)
    world = adapters.make_world(sim, episodes, seed)
    _, eps = collect_episodes(world, get_task(task).scripted_controller(sim.goal_radius, seed=seed), seed=seed)
    return eps, sim


def expert_bag(path: Path, task: str) -> Path:
    """The demonstrations as a contract rosbag2 bag (irl_trainer.data.write_rollout_bag)."""
    eps, sim = simulate_demos(task)
    return adapters.write_states_bag(path, task, eps, sim, seed=DEMO_SEED)


def run_tiny_loop(root: Path) -> Path:
    """`reproduce`-style root/runs/<task>_<mode>/ written by run_irl, one per setting."""
    for task, mode, arch in SETTINGS:
        bag = expert_bag(root / "demos" / f"{task}_expert", task)
        run_irl(IRLConfig(task=task, mode=mode, reward_net=arch, **TINY_BUDGET), [bag],
                root / "runs" / f"{task}_{mode}", progress=False)
    return root / "runs"
