"""The policy node fits on a robot: it runs, loads and validates weights without torch.

Training keeps torch; the node's modules must not import it (checked in a fresh interpreter),
a running node must not map it, numpy inference must equal the torch network it came from,
and the in-process parameter configuration (-p parameter_process:=false, no child process)
must still take and refuse weight pushes.
"""
from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from safetensors.torch import save as torch_save

from ros_graph_helpers import stop_process  # also puts the launcher's folder on sys.path
from graph_tools import GraphProbe

from policy_node.actor import ActorPolicy, ActorWeights
from policy_node.ppo.networks import Actor

NODE_MODULES = ["policy_node.policy_node", "policy_node.actor", "policy_node.observation",
                "policy_node.reward_model", "policy_node.param_service", "policy_node.irl_features",
                "policy_node.safe_weights"]


def test_node_modules_do_not_import_torch(tmp_path: Path) -> None:
    code = ("import sys, json\n"
            f"for m in {NODE_MODULES!r}: __import__(m)\n"
            "heavy = sorted(m for m in sys.modules if m.split('.')[0] in ('torch', 'scipy', 'matplotlib'))\n"
            "print(json.dumps(heavy))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout.strip().splitlines()[-1]) == []


@pytest.mark.parametrize("learned_std", [False, True])
def test_numpy_actor_equals_the_torch_network(learned_std: bool) -> None:
    torch.manual_seed(3)
    net = Actor(8, learned_std=learned_std).eval()
    obs = np.random.default_rng(2).uniform(-1, 2, size=(32, 8)).astype(np.float32)
    with torch.no_grad():
        reference = net(torch.from_numpy(obs)).clamp(-1, 1).numpy()
    # the file a training run writes (torch's safetensors writer), read back without torch
    meta = ActorPolicy(net, action_std=0.2, task="searching").metadata()
    data = torch_save({k: v.detach().clone() for k, v in net.state_dict().items()}, metadata=meta)
    policy = ActorPolicy.from_safetensors_bytes(data)
    assert isinstance(policy.weights, ActorWeights) and policy.task == "searching"
    np.testing.assert_allclose(policy.act(obs), reference, atol=1e-6)
    np.testing.assert_allclose(np.array([policy.act_one(o) for o in obs]), reference, atol=1e-6)
    # and back: the bytes it writes load in torch to the same network
    again = ActorPolicy.from_safetensors_bytes(policy.to_safetensors_bytes())
    with torch.no_grad():
        np.testing.assert_allclose(again.actor(torch.from_numpy(obs)).numpy(), reference, atol=1e-6)


def test_bad_weights_are_refused_naming_the_tensor() -> None:
    net = Actor(2)
    meta = ActorPolicy(net, task="navigation").metadata()
    good = {k: v.detach().clone() for k, v in net.state_dict().items()}
    doubled = dict(good, **{"layers.0.weight": good["layers.0.weight"].double()})
    with pytest.raises(ValueError, match=r"'layers.0.weight' has dtype float64"):
        ActorPolicy.from_safetensors_bytes(torch_save(doubled, metadata=meta), source="pushed")
    nan = dict(good, **{"layers.1.bias": torch.full_like(good["layers.1.bias"], float("nan"))})
    with pytest.raises(ValueError, match=r"'layers.1.bias' holds non-finite"):
        ActorPolicy.from_safetensors_bytes(torch_save(nan, metadata=meta))
    with pytest.raises(ValueError, match="exceeds the cap"):
        ActorPolicy.from_safetensors_bytes(torch_save(good, metadata=meta), max_bytes=100)
    with pytest.raises(ValueError, match="obs_dim is 2, this robot needs 8"):
        ActorPolicy.from_safetensors_bytes(torch_save(good, metadata=meta), expected_obs_dim=8)


def _push(probe: GraphProbe, data: bytes):
    value = ParameterValue(type=ParameterType.PARAMETER_BYTE_ARRAY, byte_array_value=list(memoryview(data).cast("c")))
    req = SetParameters.Request(parameters=[Parameter(name="actor_weights", value=value)])
    return probe.call(SetParameters, "/epuck_0/policy_node/set_parameters", req, timeout=60.0).results[0]


def test_a_running_node_maps_no_torch_and_takes_pushes_in_process(tmp_path: Path) -> None:
    actor = ActorPolicy(Actor(8), action_std=0.1, task="searching")
    path = actor.save(tmp_path / "actor.safetensors")
    proc = subprocess.Popen([sys.executable, "-m", "policy_node.policy_node", "--ros-args", "-r", "__ns:=/epuck_0",
                             "-p", f"actor_path:={path}", "-p", "parameter_process:=false"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    probe = GraphProbe("light_probe")
    try:
        client = probe.node.create_client(SetParameters, "/epuck_0/policy_node/set_parameters")
        end = time.monotonic() + 60.0
        while not client.wait_for_service(timeout_sec=0.5):
            assert proc.poll() is None, proc.stderr.read()
            assert time.monotonic() < end, "set_parameters did not appear within 60 s"
        maps = Path(f"/proc/{proc.pid}/maps").read_text()
        assert "libtorch" not in maps and "numpy" in maps
        assert Path(f"/proc/{proc.pid}/task/{proc.pid}/children").read_text().split() == []   # no child
        other = ActorPolicy(Actor(8), action_std=0.3, task="searching")
        ok = _push(probe, other.to_safetensors_bytes())
        assert ok.successful, ok.reason
        bad = _push(probe, b"not safetensors at all")
        assert not bad.successful and "actor_weights" in bad.reason
    finally:
        probe.close()
        err = stop_process(proc)
    assert "Traceback" not in err, err
