"""Exact resume of the real swarm-train: interrupted by SIGINT or SIGKILL after a checkpoint and
run again, it ends with the uninterrupted run's actor bit for bit, and the same training log."""
import csv
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
from safetensors.torch import load_file

from epuck_sim.config import SimConfig
from epuck_sim.vec_env import BatchedSwarmEnv
from policy_node.ppo.checkpoint import ENV_ACTIONS_KEY, ResumeError, list_checkpoints
from policy_node.ppo.config import PPOConfig
from policy_node.train import train

SWARM_TRAIN = str(Path(sys.executable).with_name("swarm-train"))
# 4 robots, 10 steps per update, 60 updates, a checkpoint every 5; 37-step episodes (prime), so
# every episode end falls inside a rollout, every checkpoint before update 185 lies mid-episode
# and the first one (update 5, step 13 of episode 1) already follows an auto-reset.
EPISODE_STEPS = 37
ARGS = ["--task", "searching", "--num-robots", "2", "--num-arenas", "2", "--num-boxes", "4",
        "--episode-steps", str(EPISODE_STEPS), "--robot-steps-per-update", "40", "--total-robot-steps", "2400",
        "--epochs", "2", "--checkpoint-every", "5", "--eval-every", "0", "--eval-episodes", "1", "--no-progress"]
# columns that depend on the training only (not on wall time)
SAME = ("update", "robot_steps", "episodes", "mean_return", "metric", "action_std", "policy_loss", "value_loss",
        "explained_variance", "approx_kl", "clip_fraction")


def start(out):
    return subprocess.Popen([SWARM_TRAIN, *ARGS, "--out", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def interrupt_after_first_checkpoint(procs, outs):
    """Send each run its signal as soon as its first checkpoint exists; their exit codes."""
    deadline = time.monotonic() + 120
    waiting = set(procs)
    while waiting:
        for signum in list(waiting):
            if list((outs[signum] / "checkpoints").glob("ckpt_*.json")):
                procs[signum].send_signal(signum)
                waiting.discard(signum)
            else:
                assert procs[signum].poll() is None, procs[signum].communicate()
        assert time.monotonic() < deadline, "no checkpoint within 120 s"
        time.sleep(0.02)
    for proc in procs.values():
        proc.communicate(timeout=120)
    return {signum: proc.returncode for signum, proc in procs.items()}


def log_rows(out):
    with open(out / "progress.csv", newline="") as fh:
        return [{k: row[k] for k in SAME} for row in csv.DictReader(fh)]


def test_resume_after_sigint_or_sigkill_ends_with_the_uninterrupted_actor(tmp_path):
    ref = start(tmp_path / "ref")
    outs = {signal.SIGINT: tmp_path / "sigint", signal.SIGKILL: tmp_path / "sigkill"}
    procs = {signum: start(out) for signum, out in outs.items()}
    codes = interrupt_after_first_checkpoint(procs, outs)
    assert codes == {signal.SIGINT: 130, signal.SIGKILL: -signal.SIGKILL}
    resumed_at = {}
    for signum, out in outs.items():
        rows = log_rows(out)
        assert len(rows) < 60, "the run finished before it could be interrupted"
        latest = list_checkpoints(out / "checkpoints")[-1]
        record = json.loads(latest.read_text())
        resumed_at[signum] = record["update"]
        steps = load_file(str(latest.with_suffix(".safetensors")))[ENV_ACTIONS_KEY].shape[0]
        assert steps == (record["update"] * 10) % EPISODE_STEPS > 0      # mid-episode: actions to replay
        episode = record["update"] * 10 // EPISODE_STEPS
        assert episode >= 1 and record["env_state"]["world"]["arena_episode"] == [episode] * 2
    again = {signum: start(out) for signum, out in outs.items()}
    ref_out, ref_err = ref.communicate(timeout=300)
    assert ref.returncode == 0, ref_err
    expected = load_file(str(tmp_path / "ref" / "actor.safetensors"))
    for signum, proc in again.items():
        _, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, err
        assert f"resumed from checkpoint at update {resumed_at[signum]}" in err
        assert "note:" not in err, err                                   # nothing inexact to report
        actor = load_file(str(outs[signum] / "actor.safetensors"))
        assert actor.keys() == expected.keys()
        assert all(torch.equal(actor[k], expected[k]) for k in expected), f"{signum.name}: actor differs"
        assert log_rows(outs[signum]) == log_rows(tmp_path / "ref")     # returns, losses: every update


# --- train() as a library: what it says when a resume cannot be exact --------------------------

def _tiny(total):
    return PPOConfig(total_robot_steps=total, robot_steps_per_update=60, epochs=1, eval_every=0, checkpoint_every=1)


def test_resume_without_env_state_says_it_is_not_exact(tmp_path, capsys):
    cfg = SimConfig(task="navigation", num_robots=3, episode_steps=15)
    train(_tiny(120), BatchedSwarmEnv(cfg, 2, seed=0), out_dir=tmp_path, progress=False, eval_fn=lambda p: {})
    capsys.readouterr()
    again = train(_tiny(180), BatchedSwarmEnv(cfg, 2, seed=0), out_dir=tmp_path, progress=False, eval_fn=lambda p: {})
    assert again.resumed_from_update == 2
    err = capsys.readouterr().err      # without fresh_physics the auto-reset at step 15 kept the old space
    assert "note: the checkpoint holds no environment state" in err and "will differ" in err


def test_resume_into_another_env_is_refused_by_name(tmp_path):
    cfg = SimConfig(task="navigation", num_robots=3, episode_steps=15)
    train(_tiny(120), BatchedSwarmEnv(cfg, 2, seed=0, fresh_physics=True), out_dir=tmp_path, progress=False,
          eval_fn=lambda p: {})
    before = sorted(p.name for p in (tmp_path / "checkpoints").iterdir())
    with pytest.raises(ResumeError, match=r"ckpt_000002\.json: its environment state does not fit.*num_arenas"):
        train(_tiny(180), BatchedSwarmEnv(cfg.replace(num_robots=2), 3, seed=0, fresh_physics=True),
              out_dir=tmp_path, progress=False, eval_fn=lambda p: {})
    assert sorted(p.name for p in (tmp_path / "checkpoints").iterdir()) == before
