"""Training runs: N=1 navigation beats a random policy; train() works on any env API; SIGKILL resume."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from epuck_sim.config import SimConfig
from epuck_sim.vec_env import BatchedSwarmEnv
from policy_node.evaluate import evaluate
from policy_node.ppo.config import PPOConfig
from policy_node.train import train


class RandomPolicy:
    obs_dim = 2

    def __init__(self, seed):
        self.rng = np.random.default_rng(seed)

    def act(self, obs, deterministic=True):
        return self.rng.uniform(-1, 1, size=(len(obs), 2)).astype(np.float32)


def test_small_navigation_run_beats_random(tmp_path):
    sim_cfg = SimConfig(task="navigation", num_robots=1)
    cfg = PPOConfig(total_robot_steps=32_000, seed=1, eval_every=0, checkpoint_every=0)
    result = train(cfg, BatchedSwarmEnv(sim_cfg, num_arenas=4, seed=1), out_dir=tmp_path, progress=False,
                   eval_fn=lambda p: {})
    stochastic = evaluate(result.policy, sim_cfg, episodes=8, seed=99, deterministic=False)["summary"]
    deterministic = evaluate(result.policy, sim_cfg, episodes=8, seed=99)["summary"]
    rand = evaluate(RandomPolicy(0), sim_cfg, episodes=8, seed=99)["summary"]
    print("stochastic", stochastic, "deterministic", deterministic, "random", rand)
    assert result.robot_steps == 32_000 and len(result.history) == 10
    # the critic's explained variance is logged per update, and the critic learns
    ev = [row["explained_variance"] for row in result.history]
    assert all(isinstance(v, float) and v <= 1.0 for v in ev) and ev[-1] > 0.3 and ev[-1] > ev[0]
    import csv as _csv
    logged = [float(r["explained_variance"]) for r in _csv.DictReader(open(tmp_path / "progress.csv"))]
    assert logged == pytest.approx(ev, abs=1e-6)
    assert rand["fraction_in_goal_at_end"] <= 0.125
    # the policy PPO optimised (std 0.6 this early) and its mean action both beat random widely
    assert stochastic["fraction_in_goal_at_end"] >= 0.6
    assert deterministic["fraction_in_goal_at_end"] >= 0.4
    assert (tmp_path / "actor.safetensors").is_file()
    meta = json.loads((tmp_path / "metadata.json").read_text())
    assert meta["task"] == "navigation" and meta["ppo_config"]["epochs"] == 80 and "git_revision" in meta


class TargetEnv:
    """Minimal env with the BatchedSwarmEnv API whose reward only the env knows: -|a - target|^2."""

    target = np.array([0.5, -0.5], np.float32)

    def __init__(self, num=8, horizon=25):
        self.num, self.horizon, self.t = num, horizon, 0
        self.rng = np.random.default_rng(0)

    def reset(self, seed=None):
        self.rng = np.random.default_rng(seed)
        self.t = 0
        return self.rng.normal(size=(self.num, 3)).astype(np.float32)

    def step(self, actions):
        assert actions.shape == (self.num, 2) and np.all(np.abs(actions) <= 1)
        self.t += 1
        rewards = -((actions - self.target) ** 2).sum(1).astype(np.float32)
        obs = self.rng.normal(size=(self.num, 3)).astype(np.float32)
        done = self.t % self.horizon == 0
        dones = np.full(self.num, done)
        return obs, rewards, np.zeros(self.num, bool), dones, {"terminal_observation": obs, "episode_metrics": []}


def test_train_uses_only_the_env_rewards():
    # small std: with std 0.6 the clipping at +-1 would shift the best mean beyond the target
    cfg = PPOConfig(total_robot_steps=8000, robot_steps_per_update=800, epochs=20, seed=0,
                    action_std_init=0.2, eval_every=0, checkpoint_every=0)
    result = train(cfg, TargetEnv(), progress=False)
    mean_action = result.policy.act(np.random.default_rng(1).normal(size=(64, 3)).astype(np.float32)).mean(0)
    np.testing.assert_allclose(mean_action, TargetEnv.target, atol=0.15)
    returns = [r["mean_return"] for r in result.history if r["mean_return"] != ""]
    assert returns[-1] > returns[0]


class NanEnv(TargetEnv):
    def step(self, actions):
        out = list(super().step(actions))
        out[1][0] = np.nan
        return tuple(out)


def test_entropy_coef_under_decayed_std_is_reported(capsys):
    cfg = PPOConfig(total_robot_steps=800, robot_steps_per_update=800, epochs=1, eval_every=0, checkpoint_every=0,
                    entropy_coef=0.05)
    train(cfg, TargetEnv(), progress=False)
    assert "entropy_coef=0.05 has no effect with noise='decay'" in capsys.readouterr().err
    train(PPOConfig(**{**cfg.to_dict(), "hidden": (128, 64, 32), "entropy_coef": 0.01}), TargetEnv(), progress=False)
    train(PPOConfig(**{**cfg.to_dict(), "hidden": (128, 64, 32), "noise": "learned"}), TargetEnv(), progress=False)
    assert "entropy_coef" not in capsys.readouterr().err          # default value, or a learned std


def test_non_finite_rewards_are_an_error():
    cfg = PPOConfig(total_robot_steps=800, robot_steps_per_update=800, epochs=1, eval_every=0, checkpoint_every=0)
    with pytest.raises(ValueError, match="non-finite rewards"):
        train(cfg, NanEnv(), progress=False)


def run_cli(out, extra=()):
    cmd = [sys.executable, "-m", "policy_node.train", "--task", "navigation", "--num-robots", "1", "--num-arenas", "1",
           "--episode-steps", "100", "--total-robot-steps", "4000", "--robot-steps-per-update", "200",
           "--epochs", "2", "--checkpoint-every", "2", "--eval-every", "0", "--eval-episodes", "1",
           "--no-progress", "--out", str(out), *extra]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_sigkill_resume_loses_at_most_one_checkpoint_interval(tmp_path):
    proc = run_cli(tmp_path)
    ckpts = tmp_path / "checkpoints"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(list(ckpts.glob("ckpt_*.json"))) < 2 and proc.poll() is None:
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    rows = (tmp_path / "progress.csv").read_text().splitlines()[1:]
    done_before_kill = int(rows[-1].split(",")[0])
    assert done_before_kill < 20, "run finished before it could be killed"
    resumed = run_cli(tmp_path)
    out, err = resumed.communicate(timeout=120)
    assert resumed.returncode == 0, err
    resumed_at = int(err.split("resumed from checkpoint at update ")[1].split()[0])
    assert done_before_kill - resumed_at <= 2          # at most one checkpoint interval lost
    assert json.loads(out)["robot_steps"] == 4000
    updates = [int(line.split(",")[0]) for line in (tmp_path / "progress.csv").read_text().splitlines()[1:]]
    assert updates == list(range(1, 21))               # log rewound to the checkpoint, no duplicates


def test_resume_refuses_a_checkpoint_of_another_config(tmp_path):
    cfg = PPOConfig(total_robot_steps=1600, robot_steps_per_update=800, epochs=1, eval_every=0, checkpoint_every=1)
    train(cfg, TargetEnv(), out_dir=tmp_path, progress=False)
    again = train(cfg, TargetEnv(), out_dir=tmp_path, progress=False)
    assert again.resumed_from_update == 2 and again.robot_steps == 1600
    with pytest.raises(ValueError, match=r"different PPOConfig field\(s\) \['epochs'\]"):
        train(PPOConfig(**{**cfg.to_dict(), "hidden": (128, 64, 32), "epochs": 2}), TargetEnv(), out_dir=tmp_path,
              progress=False)
    fresh = train(PPOConfig(**{**cfg.to_dict(), "hidden": (128, 64, 32), "epochs": 2}), TargetEnv(),
                  out_dir=tmp_path, progress=False, resume=False)
    assert fresh.resumed_from_update is None
    from policy_node.ppo.checkpoint import list_checkpoints
    saved = [json.loads(p.read_text())["ppo_config"]["epochs"] for p in list_checkpoints(tmp_path / "checkpoints")]
    assert saved == [2, 2]


def test_same_seed_same_actor():
    sim_cfg = SimConfig(task="searching", num_robots=2)
    cfg = PPOConfig(total_robot_steps=1600, robot_steps_per_update=400, epochs=3, seed=5, eval_every=0,
                    checkpoint_every=0)
    runs = [train(cfg, BatchedSwarmEnv(sim_cfg, num_arenas=2, seed=5), progress=False, eval_fn=lambda p: {})
            for _ in range(2)]
    a, b = (r.policy.actor.state_dict() for r in runs)
    assert all(torch.equal(a[k], b[k]) for k in a)   # (safetensors header key order is not canonical)
    assert runs[0].history[-1]["policy_loss"] == runs[1].history[-1]["policy_loss"]


# --- the real swarm-train console script: one-line errors, Ctrl-C, damaged checkpoints ---------

SWARM_TRAIN = [str(Path(sys.executable).with_name("swarm-train"))]
TINY = ["--task", "navigation", "--num-robots", "1", "--num-arenas", "1", "--episode-steps", "100",
        "--robot-steps-per-update", "200", "--epochs", "2", "--checkpoint-every", "1", "--eval-every", "0",
        "--eval-episodes", "1", "--no-progress"]


def swarm_train(out, steps=800, extra=(), timeout=180):
    return subprocess.run([*SWARM_TRAIN, *TINY, "--total-robot-steps", str(steps), "--out", str(out), *extra],
                          capture_output=True, text=True, timeout=timeout)


def one_line(stderr):
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert "Traceback" not in stderr and len(lines) == 1, stderr
    return lines[0]


def test_cli_out_under_a_file_is_one_line_exit_2(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    run = swarm_train(blocker / "run")
    assert run.returncode == 2
    line = one_line(run.stderr)
    assert line.startswith("swarm-train: --out") and str(blocker) in line and "not a directory" in line


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_cli_ctrl_c_or_sigterm_is_one_line_exit_130_or_143_and_resumable(tmp_path, signum, code):
    cmd = [*SWARM_TRAIN, *TINY, "--total-robot-steps", "400000", "--out", str(tmp_path)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not list((tmp_path / "checkpoints").glob("ckpt_*.json")):
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    proc.send_signal(signum)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    line = one_line(err)
    assert "interrupted" in line and "checkpoints" in line and "resume" in line
    assert ("by SIGTERM" in line) == (signum == signal.SIGTERM), line
    kept = sorted(p.name for p in (tmp_path / "checkpoints").glob("ckpt_*.json"))
    assert kept and f"update {int(kept[-1][5:11])}" in line
    # the same command with a budget that ends soon resumes from the kept checkpoint
    resumed = swarm_train(tmp_path, steps=(int(kept[-1][5:11]) + 1) * 200)
    assert resumed.returncode == 0, resumed.stderr
    assert f"resumed from checkpoint at update {int(kept[-1][5:11])}" in resumed.stderr


def _damage(path):
    data = path.read_bytes()
    path.write_bytes(data[:len(data) // 2])


def test_cli_skips_a_damaged_latest_checkpoint_by_name(tmp_path):
    assert swarm_train(tmp_path, steps=600).returncode == 0          # checkpoints 2 and 3 kept
    _damage(tmp_path / "checkpoints" / "ckpt_000003.safetensors")
    run = swarm_train(tmp_path, steps=800)
    assert run.returncode == 0, run.stderr
    assert "skipping damaged checkpoint ckpt_000003.json" in run.stderr
    assert "resumed from checkpoint at update 2" in run.stderr
    assert json.loads(run.stdout)["robot_steps"] == 800


def test_cli_refuses_when_every_checkpoint_is_damaged_and_deletes_nothing(tmp_path):
    assert swarm_train(tmp_path, steps=600).returncode == 0
    for st in (tmp_path / "checkpoints").glob("*.safetensors"):
        _damage(st)
    before = {p.name: p.read_bytes() for p in (tmp_path / "checkpoints").iterdir()}
    progress = (tmp_path / "progress.csv").read_text()
    run = swarm_train(tmp_path, steps=800)
    assert run.returncode == 2 and "Traceback" not in run.stderr
    assert "none of the 2 checkpoint(s) loads" in run.stderr and "--no-resume" in run.stderr
    assert "ckpt_000002" in run.stderr and "ckpt_000003" in run.stderr
    assert {p.name: p.read_bytes() for p in (tmp_path / "checkpoints").iterdir()} == before
    assert (tmp_path / "progress.csv").read_text() == progress       # no restart from update 0


def test_progress_off_a_terminal_is_one_summary_line(capsys):
    """A progress bar only on a terminal; in a log (pytest's captured stderr is not a tty)
    one line says what the PPO phase did, with no carriage-return updates."""
    cfg = PPOConfig(total_robot_steps=1600, robot_steps_per_update=800, epochs=1, eval_every=0, checkpoint_every=0)
    train(cfg, TargetEnv(), progress=True, task="navigation")
    err = capsys.readouterr().err
    assert "\r" not in err
    (line,) = [x for x in err.splitlines() if x.startswith("[PPO navigation]")]
    assert "1600 robot-steps in" in line and "/s)" in line
