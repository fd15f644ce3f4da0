"""The learned reward on the live graph: reward weights pushed to real policy_node processes.

One lockstep graph (searching, 2 robots, recorder on) runs 3 episodes. Before the start,
robot 0 gets reward network A (segmented, the paper's 5-15-1) and robot 1 network C
(continuous, the linear architecture) over the standard SetParameters service; while it
runs, robot 0 gets network B (continuous, the 5-32-32-1 architecture) and robot 1 a series of
bad weights, each of which must be rejected with a reason. Afterwards the bag's
irl_reward values must equal the offline computation (the data loader, irl_trainer's
features and the torch RewardNet) on the same recorded steps: robot 1 all C (the rejections
changed nothing), robot 0 A up to one switch step and B from there on.
"""
from __future__ import annotations

import json
import random
import re
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from safetensors.torch import save as st_save
from std_msgs.msg import Float32

from ros_graph_helpers import Listener, constant_actor, save, wait_until
from graph_tools import GraphProbe
from launch_graph import Graph, GraphConfig

ROBOTS = 2
EPISODES = 3
STEPS = 150
TASK = "searching"
MAX_REWARD_BYTES = 16 * 1024     # small, so that the oversized push stays small (rclpy turns a
                                 # byte array into one Python object per byte: ~1 s per MiB)


def reward_file(work: Path, name: str, seed: int, mode: str, task: str = TASK,
                arch: str = "paper_mlp") -> Path:
    from irl_trainer.reward_net import init_reward_net, save_reward_net
    net = init_reward_net(seed, arch)
    with torch.no_grad():          # larger weights than the default init: visible differences
        net.layers[0].weight.mul_(4.0)
        net.layers[-1].weight.mul_(3.0)
    return save_reward_net(net, work / f"{name}.safetensors", task, mode,
                           {"round": seed, "ppo_offset": 0.5, "ppo_scale": 2.0})


def push(probe: GraphProbe, robot: int, name: str, data: bytes | str):
    if isinstance(data, str):
        value = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=data)
    else:
        value = ParameterValue(type=ParameterType.PARAMETER_BYTE_ARRAY,
                               byte_array_value=[bytes([b]) for b in data])
    req = SetParameters.Request(parameters=[Parameter(name=name, value=value)])
    resp = probe.call(SetParameters, f"/epuck_{robot}/policy_node/set_parameters", req, timeout=30.0)
    return resp.results[0]


def bad_reward_weights(work: Path) -> dict[str, tuple[bytes, str]]:
    from irl_trainer.reward_net import init_reward_net
    from policy_node.reward_model import FORMAT
    tensors = {k: v.clone() for k, v in init_reward_net(5).state_dict().items()}
    meta = {"format": FORMAT, "task": TASK, "mode": "continuous", "extra": "{}"}
    nan = dict(tensors)
    nan["fc2.weight"] = nan["fc2.weight"].clone()
    nan["fc2.weight"][0, 3] = float("nan")
    shaped = dict(tensors)
    shaped["fc1.weight"] = torch.zeros(15, 4)
    doubles = {k: v.double() for k, v in tensors.items()}
    extra_name = dict(tensors, **{"fc3.weight": torch.zeros(1)})
    return {
        "nan": (st_save(nan, metadata=meta), r"'fc2\.weight' holds non-finite"),
        "mis-shaped": (st_save(shaped, metadata=meta), r"'fc1\.weight' has shape \(15, 4\)"),
        "wrong task": (reward_file(work, "nav", 1, "continuous", "navigation").read_bytes(),
                       "task 'navigation', this robot runs 'searching'"),
        "wrong mode": (st_save(tensors, metadata=dict(meta, mode="binned")), "mode is 'binned'"),
        "wrong format": (st_save(tensors, metadata=dict(meta, format="other/1")), "format"),
        "names": (st_save(extra_name, metadata=meta), r"unexpected tensor\(s\) \['fc3\.weight'\]"),
        "architecture": (st_save(tensors, metadata=dict(meta, architecture="transformer", layer_sizes="5,15,1")),
                         "unknown reward architecture 'transformer'"),
        "layers of another architecture": (
            st_save(tensors, metadata=dict(meta, architecture="mlp_32_32", layer_sizes="5,32,32,1")),
            r"missing tensor\(s\) \['fc3\.bias', 'fc3\.weight'\]"),
        "dtype": (st_save(doubles, metadata=meta), "dtype float64"),
        "garbage": (random.Random(0).randbytes(3000), "truncated|not a safetensors|not a readable"),
        "oversized": (bytes(MAX_REWARD_BYTES + 1), "exceeds? the cap"),
        "empty": (b"", "empty"),
    }


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> dict:
    work = tmp_path_factory.mktemp("irl_reward")
    actor = save(constant_actor("searching", 1.5, 0.3), work / "actor.safetensors")   # wide circles
    nets = {"A": reward_file(work, "A", 11, "segmented"),
            "B": reward_file(work, "B", 12, "continuous", arch="mlp_32_32"),
            "C": reward_file(work, "C", 13, "continuous", arch="linear")}
    cfg = GraphConfig(task=TASK, num_robots=ROBOTS, mode="lockstep", seed=5, episodes=EPISODES,
                      episode_steps=STEPS, actor=actor, record=str(work / "bag"), log_dir=str(work / "logs"),
                      sim_params={"stats_path": str(work / "stats.json")},
                      policy_params={"max_reward_bytes": MAX_REWARD_BYTES})
    out: dict = {"work": work, "nets": nets, "rejections": {}}
    with GraphProbe("irl_reward_test") as probe, Graph(cfg) as graph:
        listener = Listener(probe, {f"/epuck_{i}/irl_reward": Float32 for i in range(ROBOTS)})
        graph.start()
        graph.wait_ready(probe)
        for robot, net in ((0, "A"), (1, "C")):
            result = push(probe, robot, "reward_weights", nets[net].read_bytes())
            assert result.successful, result.reason
        graph.set_paused(probe, False)
        wait_until(lambda: listener.count("/epuck_0/irl_reward") >= 40, 60, probe.spin_for,
                   "irl_reward from robot 0")
        # irl_rewards seen before the request were all computed with A (the count seen after
        # the answer is no bound: the probe may still hold unprocessed messages then)
        out["before_b"] = listener.count("/epuck_0/irl_reward")
        result = push(probe, 0, "reward_weights", nets["B"].read_bytes())
        assert result.successful, result.reason
        for case, (data, _) in bad_reward_weights(work).items():
            out["rejections"][case] = push(probe, 1, "reward_weights", data)
        out["rejections"]["missing file"] = push(probe, 1, "reward_path", str(work / "missing.safetensors"))
        out["alive_after_rejections"] = graph.policies[1].poll() is None
        end = time.monotonic() + 120
        while graph.sim.poll() is None:
            assert time.monotonic() < end, "the simulation did not finish in 120 s"
            probe.spin_for(0.05)
        assert graph.sim.poll() == 0, (work / "logs" / "sim_node.log").read_text()[-2000:]
    from irl_trainer.bags import BagReader
    msgs: dict[str, list] = {}
    for m in BagReader(work / "bag").messages():
        msgs.setdefault(m.topic, []).append(m)
    out["msgs"] = msgs
    out["stats"] = json.loads((work / "stats.json").read_text())
    return out


def offline_rewards(run: dict, robot: int, net: str) -> np.ndarray:
    """R_omega of every recorded step of one robot, computed as the offline IRL does: the
    recorded raw LS0 / LS7 counts and flags, cut into episodes where the stamps skip a period
    (the in-band boundary), through irl_trainer's features and the torch RewardNet."""
    from epuck_sim import ros_contract as rc
    from policy_node.irl_features import features_from_sequences
    from irl_trainer.reward_net import load_reward_net
    model, meta = load_reward_net(run["nets"][net])
    msgs = run["msgs"]
    ls0, ls7 = msgs[f"/epuck_{robot}/ls0"], msgs[f"/epuck_{robot}/ls7"]
    flags = [m.data.data for m in msgs[f"/epuck_{robot}/task_flag"]]
    stamps = np.array([rc.stamp_to_ns(m.data.header.stamp) for m in ls0])
    assert [rc.stamp_to_ns(m.data.header.stamp) for m in ls7] == stamps.tolist()
    raw = np.array([[a.data.illuminance, b.data.illuminance] for a, b in zip(ls0, ls7)])
    cuts = np.nonzero(np.diff(stamps) > 1.5 * 64_000_000)[0] + 1
    seqs = [(r, f) for r, f in zip(np.split(raw, cuts), np.split(np.array(flags, dtype=float), cuts))]
    assert len(seqs) == EPISODES
    return model.reward(features_from_sequences(TASK, seqs, meta["mode"]))


def irl_values(run: dict, robot: int) -> np.ndarray:
    return np.array([m.data.data for m in run["msgs"][f"/epuck_{robot}/irl_reward"]], dtype=np.float64)


def test_run_finished_and_irl_reward_is_published_on_every_rewarded_step(run: dict) -> None:
    assert run["stats"]["command_timeouts"] == 0
    assert run["stats"]["observations"] == EPISODES * (STEPS + 1)
    for i in range(ROBOTS):
        assert len(run["msgs"][f"/epuck_{i}/reward"]) == EPISODES * STEPS
        assert len(run["msgs"][f"/epuck_{i}/irl_reward"]) == EPISODES * STEPS


def test_irl_reward_equals_the_offline_computation(run: dict) -> None:
    from policy_node.reward_model import load_reward_model
    assert [load_reward_model(run["nets"][n]).arch.name for n in "ABC"] == ["paper_mlp", "mlp_32_32", "linear"]
    got = irl_values(run, 1)
    want = offline_rewards(run, 1, "C")
    assert np.std(want) > 1e-3, "the test run does not exercise the reward network"
    bad = np.nonzero(np.abs(got - want) > 1e-5)[0]
    assert bad.size == 0, (f"{bad.size} of {len(got)} steps differ, first {bad[:20].tolist()}; "
                           f"got {got[bad[:5]].tolist()}, offline {want[bad[:5]].tolist()}")


def test_pushed_weights_replace_the_reward_network_at_one_step(run: dict) -> None:
    got = irl_values(run, 0)
    a, b = offline_rewards(run, 0, "A"), offline_rewards(run, 0, "B")
    matches_a = np.abs(got - a) < 1e-5
    matches_b = np.abs(got - b) < 1e-5
    switch = int(np.argmin(matches_a)) if not matches_a.all() else len(got)
    assert run["before_b"] <= switch < len(got), f"switch at step {switch}, at least {run['before_b']} expected"
    assert matches_a[:switch].all() and matches_b[switch:].all()
    assert not np.allclose(a[switch:], b[switch:], atol=1e-3)


@pytest.mark.parametrize("case", ["nan", "mis-shaped", "wrong task", "wrong mode", "wrong format", "names",
                                  "architecture", "layers of another architecture",
                                  "dtype", "garbage", "oversized", "empty", "missing file"])
def test_bad_reward_weights_are_rejected_with_a_reason(run: dict, case: str) -> None:
    result = run["rejections"][case]
    assert not result.successful
    reason = {"missing file": "not found"}.get(case) or bad_reward_weights(run["work"])[case][1]
    assert re.search(reason, result.reason), result.reason
    assert run["alive_after_rejections"]


