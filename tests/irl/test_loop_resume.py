"""The offline loop as a user runs it (`swarm-irl train` processes): the learner's arena comes
from the bags, reruns resume after SIGINT and SIGKILL with the same final metrics as an
uninterrupted run, a different configuration or a changed file is refused, --fresh starts
again."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from epuck_sim.config import SimConfig
from epuck_sim.tasks import get_task
from irl_trainer.irl import adapters
from irl_trainer.irl.rollouts import collect_episodes

TINY = ["--rounds", "3", "--robot-steps-per-round", "1200", "--ppo-epochs", "2", "--ppo-arenas", "1",
        "--collect-episodes", "1", "--eval-episodes", "1", "--coverage-per-source", "200",
        "--epic-samples", "16", "--ppo", "robot_steps_per_update=400", "--quiet"]
#: what legitimately differs between two runs of the same command: wall times, dates,
#: absolute paths of the run directory and the hashes (safetensors headers order their keys
#: differently from one process to the next)
VOLATILE = {"timing_s", "history", "versions", "artefacts", "policy", "reward", "bag", "next_reward",
            "policy_path", "reward_path", "status"}


def write_bag(path: Path, sim: SimConfig, episodes: int, seed: int) -> Path:
    world = adapters.make_world(sim, episodes, seed)
    _, eps = collect_episodes(world, get_task(sim.task).scripted_controller(sim.goal_radius, seed=seed), seed=seed)
    return adapters.write_states_bag(path, sim.task, eps, sim, seed=seed)


def swarm_irl(*args: str, **kw: Any) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "irl_trainer.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


def train_cmd(bag: Path, out: Path, *extra: str) -> list[str]:
    return ["train", "--task", "navigation", "--mode", "continuous", "--expert", str(bag),
            "--out", str(out), *TINY, *extra]


def finish(proc: subprocess.Popen, timeout: float = 240) -> tuple[int, str, str]:
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, out, err


def metrics(out: Path) -> dict:
    return json.loads((out / "metrics.json").read_text())


def stable(x: Any) -> Any:
    """x without the fields that differ between two runs of one command."""
    if isinstance(x, dict):
        return {k: stable(v) for k, v in x.items() if k not in VOLATILE}
    if isinstance(x, list):
        return [stable(v) for v in x]
    return x


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    sim = SimConfig(task="navigation", num_robots=2, episode_steps=60)
    return write_bag(tmp_path_factory.mktemp("demos") / "nav", sim, 2, 3)


@pytest.fixture(scope="module")
def reference(bag: Path, tmp_path_factory: pytest.TempPathFactory) -> dict:
    out = tmp_path_factory.mktemp("reference") / "run"
    code, _, err = finish(swarm_irl(*train_cmd(bag, out)))
    assert code == 0, err[-3000:]
    return metrics(out)


def test_the_learner_trains_in_the_arena_the_bags_describe(tmp_path: Path) -> None:
    sim = SimConfig(task="navigation", num_robots=4, episode_steps=500, goal_center=(-0.8, 0.3))
    bag = write_bag(tmp_path / "goal_moved", sim, 1, 11)
    out = tmp_path / "run"
    code, _, err = finish(swarm_irl("train", "--task", "navigation", "--mode", "continuous",
                                    "--expert", str(bag), "--out", str(out), *TINY,
                                    "--rounds", "1"))
    assert code == 0, err[-3000:]
    m = metrics(out)
    learner = m["arena"]["learner"]
    assert learner["goal_center"] == [-0.8, 0.3] and learner["num_robots"] == 4
    assert learner["episode_steps"] == 500 and m["arena"]["overrides"] == {}
    assert m["arena"]["bags"]["goal_center"] == [-0.8, 0.3]
    assert m["arena"]["evaluation_episode_steps"] == 500         # ratios on equal lengths
    assert m["expert"]["accounts"][0]["complete_episodes"] == 1
    assert "learner's simulator: navigation, 4 robots, goal (-0.8, 0.3)" in err
    rec = m["rounds"][0]
    assert rec["learner_rows"]["collected"] == 4 * 500           # 4 robots x 500 steps of pi_0
    assert m["status"] == "finished"


def test_an_explicit_arena_override_is_logged_and_recorded(bag: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    code, _, err = finish(swarm_irl(*train_cmd(bag, out, "--rounds", "1",
                                               "--arena-overrides", "goal_radius=0.3")))
    assert code == 0, err[-3000:]
    m = metrics(out)
    assert m["arena"]["overrides"] == {"goal_radius": 0.3}
    assert m["arena"]["learner"]["goal_radius"] == 0.3 and m["arena"]["bags"]["goal_radius"] == 0.25
    assert "overrides {'goal_radius': 0.3}" in err


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["SIGINT", "SIGKILL"])
def test_an_interrupted_run_resumes_and_ends_as_an_uninterrupted_one(bag: Path, reference: dict,
                                                                     tmp_path: Path, sig) -> None:
    out = tmp_path / "run"
    proc = swarm_irl(*train_cmd(bag, out))
    end = time.monotonic() + 240
    while True:                                  # round 0 finished: interrupt in round 1
        assert proc.poll() is None, proc.communicate()[1][-3000:]
        assert time.monotonic() < end, "round 0 did not finish in 240 s"
        try:
            if metrics(out).get("rounds_finished", 0) >= 1:
                break
        except (FileNotFoundError, ValueError):
            pass
        time.sleep(0.02)
    os.kill(proc.pid, sig)
    code, _, err = finish(proc, 60)
    stopped = metrics(out)
    done = stopped["rounds_finished"]
    assert 1 <= done < 3, "the run finished before the signal"
    if sig == signal.SIGINT:
        assert code == 130
        assert err.strip().splitlines()[-1] == f"swarm-irl: interrupted; the finished rounds are in {out}"
        assert "Traceback" not in err
        assert stopped["status"] == f"interrupted after round {done - 1}" and "final" not in stopped
    else:
        assert code == -signal.SIGKILL and stopped["status"] == "running" and "final" not in stopped
    code, _, err = finish(swarm_irl(*train_cmd(bag, out)))        # the same command again
    assert code == 0, err[-3000:]
    assert f"{done} of 3 rounds finished, continuing at round {done}" in err
    assert f"round {done - 1}: PPO" not in err                     # finished rounds not redone
    resumed = metrics(out)
    assert resumed["status"] == "finished"
    assert any(e["event"] == f"resumed at round {done}" for e in resumed["history"])
    for key in ("rounds", "final", "round_selection", "state_match", "expert", "arena"):
        assert stable(resumed[key]) == stable(reference[key]), key


def test_rerunning_a_finished_run_does_nothing_and_fresh_starts_again(bag: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = train_cmd(bag, out, "--rounds", "1")
    assert finish(swarm_irl(*args))[0] == 0
    before = (out / "metrics.json").read_text()
    code, _, err = finish(swarm_irl(*args))
    assert code == 0 and "all 1 rounds are finished already; nothing to do" in err
    assert (out / "metrics.json").read_text() == before
    code, _, err = finish(swarm_irl(*args, "--fresh"))
    assert code == 0, err[-3000:]
    assert (out / "superseded_0" / "metrics.json").read_text() == before
    assert (out / "superseded_0" / "policy_round0" / "actor.safetensors").is_file()
    assert metrics(out)["history"][0]["event"] == "started"


def test_a_different_configuration_or_a_changed_file_is_refused(bag: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert finish(swarm_irl(*train_cmd(bag, out, "--rounds", "1")))[0] == 0
    code, _, err = finish(swarm_irl(*train_cmd(bag, out, "--rounds", "1", "--seed", "5",
                                               "--no-warm-start")))
    assert code == 2
    line = err.strip().splitlines()[-1]
    assert line.startswith("swarm-irl: error: ") and "different configuration" in line
    assert "config.budget.seed: 0 then, 5 now" in line and "config.recipe.warm_start: True then, False now" in line
    policy = out / "policy_round0" / "actor.safetensors"
    policy.write_bytes(policy.read_bytes()[:-1] + b"\0")
    code, _, err = finish(swarm_irl(*train_cmd(bag, out, "--rounds", "1")))   # the same command
    assert code == 2 and f"{policy}: changed since round 0 wrote it" in err


def test_a_run_recorded_before_the_reward_net_field_resumes_under_the_paper_network(tmp_path: Path) -> None:
    from irl_trainer.algorithm.config import IRLConfig
    from irl_trainer.algorithm.rounds import RUN_FORMAT, ResumeError, check_resumable
    head = {"format": RUN_FORMAT, "config": IRLConfig().to_dict(), "collector": {"kind": "sim"},
            "arena": {}, "expert": {"bags": ["demo"], "bag_sha256": {}}}
    before = json.loads(json.dumps(head))
    del before["config"]["recipe"]["reward_net"]
    assert check_resumable(tmp_path, before, head) == []
    other = dict(head, config=IRLConfig(reward_net="linear").to_dict())
    with pytest.raises(ResumeError, match=r"recipe\.reward_net: 'paper_mlp' then, 'linear' now"):
        check_resumable(tmp_path, before, other)
