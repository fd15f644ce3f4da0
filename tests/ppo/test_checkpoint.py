"""Checkpoints and actor files: exact round trip; damaged or malicious data is rejected by name."""
import json
import math
import struct

import numpy as np
import pytest
import torch
from safetensors.torch import save as st_save

from policy_node.actor import ACTOR_FORMAT, ActorPolicy, load_actor
from policy_node.ppo import checkpoint as ckpt
from policy_node.ppo.algorithm import Batch, make_optimizer, ppo_update
from policy_node.ppo.config import PPOConfig
from policy_node.ppo.networks import Actor, Critic


def trained_learner(seed=0, obs_dim=2):
    torch.manual_seed(seed)
    cfg = PPOConfig(epochs=2)
    actor, critic = Actor(obs_dim), Critic(obs_dim)
    opt = make_optimizer(actor, critic, cfg)
    n = 64
    batch = Batch(torch.randn(n, obs_dim), torch.randn(n, 2), torch.randn(n) - 2, torch.randn(n), torch.randn(n))
    ppo_update(actor, critic, opt, batch, cfg, 0.5)
    gen = torch.Generator().manual_seed(seed)
    torch.randn(5, generator=gen)
    return actor, critic, opt, gen


def save(tmp_path, update=3):
    actor, critic, opt, gen = trained_learner()
    policy = ActorPolicy(actor, action_std=0.5, task="navigation")
    path = ckpt.save_checkpoint(tmp_path, update, actor, critic, opt, gen, {"robot_steps": 10}, policy.metadata())
    return path, (actor, critic, opt, gen)


def test_checkpoint_round_trip_is_exact(tmp_path):
    path, (actor, critic, opt, gen) = save(tmp_path)
    a2, c2, g2 = Actor(2), Critic(2), torch.Generator()
    o2 = make_optimizer(a2, c2, PPOConfig())
    record, tensors = ckpt.read_checkpoint(path, a2, c2)
    ckpt.apply_checkpoint(tensors, a2, c2, o2, g2)
    assert record["update"] == 3 and record["robot_steps"] == 10
    for m1, m2 in ((actor, a2), (critic, c2)):
        for (k, v), (k2, v2) in zip(m1.state_dict().items(), m2.state_dict().items()):
            assert k == k2 and torch.equal(v, v2)
    s1, s2 = opt.state_dict()["state"], o2.state_dict()["state"]
    assert s1.keys() == s2.keys()
    for i in s1:
        for key in ("exp_avg", "exp_avg_sq", "step"):
            assert torch.equal(torch.as_tensor(s1[i][key]), torch.as_tensor(s2[i][key]))
    assert torch.equal(torch.randn(4, generator=gen), torch.randn(4, generator=g2))
    # and the checkpoint file also loads as an actor
    policy = load_actor(path.with_suffix(".safetensors"))
    obs = np.random.default_rng(0).normal(size=(7, 2)).astype(np.float32)
    np.testing.assert_array_equal(policy.act(obs), ActorPolicy(actor).act(obs))


def test_only_newest_checkpoints_are_kept(tmp_path):
    actor, critic, opt, gen = trained_learner()
    for update in (1, 2, 3):
        ckpt.save_checkpoint(tmp_path, update, actor, critic, opt, gen, {"robot_steps": update}, {}, keep=2)
    assert [p.name for p in ckpt.list_checkpoints(tmp_path)] == ["ckpt_000002.json", "ckpt_000003.json"]
    assert not (tmp_path / "ckpt_000001.safetensors").exists()


def test_truncated_checkpoint_is_rejected_and_skipped(tmp_path):
    actor, critic, opt, gen = trained_learner()
    ckpt.save_checkpoint(tmp_path, 1, actor, critic, opt, gen, {"robot_steps": 1}, {})
    good = ckpt.save_checkpoint(tmp_path, 2, actor, critic, opt, gen, {"robot_steps": 2}, {})
    st = good.with_suffix(".safetensors")
    st.write_bytes(st.read_bytes()[:-100])
    with pytest.raises(ValueError, match="SHA-256"):
        ckpt.read_checkpoint(good, Actor(2), Critic(2))
    lines = []
    record, _ = ckpt.latest_checkpoint(tmp_path, Actor(2), Critic(2), log=lines.append)
    assert record["update"] == 1
    assert len(lines) == 2 and "ckpt_000002.json" in lines[0] and "SHA-256" in lines[0]
    assert "ckpt_000001.json" in lines[1]


def test_latest_checkpoint_names_the_skipped_one_on_stderr(tmp_path, capsys):
    actor, critic, opt, gen = trained_learner()
    ckpt.save_checkpoint(tmp_path, 1, actor, critic, opt, gen, {"robot_steps": 1}, {})
    ckpt.save_checkpoint(tmp_path, 2, actor, critic, opt, gen, {"robot_steps": 2}, {})
    (tmp_path / "ckpt_000002.json").write_text("{not json")
    record, _ = ckpt.latest_checkpoint(tmp_path, Actor(2), Critic(2))
    assert record["update"] == 1
    captured = capsys.readouterr()
    assert captured.out == "" and "skipping damaged checkpoint ckpt_000002.json" in captured.err


def test_all_checkpoints_damaged_is_refused_and_nothing_is_deleted(tmp_path):
    actor, critic, opt, gen = trained_learner()
    for update in (1, 2):
        ckpt.save_checkpoint(tmp_path, update, actor, critic, opt, gen, {"robot_steps": update}, {})
    for st in tmp_path.glob("*.safetensors"):
        st.write_bytes(st.read_bytes()[:50])
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    with pytest.raises(ckpt.ResumeError, match=r"none of the 2 checkpoint\(s\) loads.*--no-resume"):
        ckpt.latest_checkpoint(tmp_path, Actor(2), Critic(2), log=lambda line: None)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before
    assert ckpt.latest_checkpoint(tmp_path / "absent", Actor(2), Critic(2)) is None


def test_checkpoint_for_another_network_names_the_tensor(tmp_path):
    path, _ = save(tmp_path)
    with pytest.raises(ValueError, match=r"actor\.layers\.0\.weight.*shape"):
        ckpt.read_checkpoint(path, Actor(8), Critic(8))


def test_nan_in_checkpoint_is_rejected(tmp_path):
    path, _ = save(tmp_path)
    st = path.with_suffix(".safetensors")
    from safetensors.torch import load
    tensors = load(st.read_bytes())
    tensors["critic.layers.1.bias"][0] = float("nan")
    data = st_save(tensors)
    st.write_bytes(data)
    record = json.loads(path.read_text())
    import hashlib
    record["sha256"] = hashlib.sha256(data).hexdigest()
    path.write_text(json.dumps(record))
    with pytest.raises(ValueError, match=r"critic\.layers\.1\.bias.*non-finite"):
        ckpt.read_checkpoint(path, Actor(2), Critic(2))


# --- actor bytes pushed at run time --------------------------------------------------------

def policy_bytes(**meta_override):
    torch.manual_seed(1)
    policy = ActorPolicy(Actor(8), action_std=0.3, task="searching")
    tensors = {k: v.clone() for k, v in policy.actor.state_dict().items()}
    return policy, tensors, {**policy.metadata(), **meta_override}


def test_actor_bytes_round_trip_is_exact():
    policy, _, _ = policy_bytes()
    clone = ActorPolicy.from_safetensors_bytes(policy.to_safetensors_bytes(), expected_obs_dim=8)
    assert clone.task == "searching" and clone.action_std == 0.3 and clone.obs_dim == 8
    for k, v in policy.actor.state_dict().items():
        assert torch.equal(v, clone.actor.state_dict()[k])


def test_learned_std_actor_round_trip(tmp_path):
    actor = Actor(2, learned_std=True, log_std_init=math.log(0.4))
    policy = ActorPolicy(actor, task="navigation")
    loaded = load_actor(policy.save(tmp_path / "actor.safetensors"))
    assert loaded.noise == "learned"
    torch.testing.assert_close(loaded.actor.log_std, actor.log_std, rtol=0, atol=0)


@pytest.mark.parametrize("mutate,match", [
    (lambda t, m: t.__setitem__("layers.0.weight", torch.zeros(3, 3)), r"layers\.0\.weight.*shape"),
    (lambda t, m: t.__setitem__("layers.2.bias", torch.full((32,), float("inf"))), r"layers\.2\.bias.*non-finite"),
    (lambda t, m: t.__setitem__("layers.1.bias", torch.zeros(64, dtype=torch.float64)), r"layers\.1\.bias.*dtype"),
    (lambda t, m: t.pop("layers.3.weight"), r"missing.*layers\.3\.weight"),
    (lambda t, m: t.__setitem__("evil", torch.zeros(1)), r"unexpected.*evil"),
    (lambda t, m: m.__setitem__("format", "other"), r"format"),
    (lambda t, m: m.__setitem__("obs_dim", "eight"), r"obs_dim"),
    (lambda t, m: m.__setitem__("hidden", "128,64"), r"unexpected.*layers\.3"),
    (lambda t, m: m.__setitem__("action_std", "nan"), r"action_std"),
])
def test_bad_actor_bytes_are_rejected_with_a_reason(mutate, match):
    _, tensors, meta = policy_bytes()
    mutate(tensors, meta)
    with pytest.raises(ValueError, match=match):
        ActorPolicy.from_safetensors_bytes(st_save(tensors, metadata=meta))


def test_size_cap_truncation_garbage_and_wrong_obs_dim():
    policy, _, _ = policy_bytes()
    data = policy.to_safetensors_bytes()
    with pytest.raises(ValueError, match="exceeds the cap"):
        ActorPolicy.from_safetensors_bytes(data, max_bytes=len(data) - 1)
    for cut in (3, 20, len(data) - 7):
        with pytest.raises(ValueError, match="truncated|corrupt"):
            ActorPolicy.from_safetensors_bytes(data[:cut])
    with pytest.raises(ValueError, match="not a safetensors"):
        ActorPolicy.from_safetensors_bytes(struct.pack("<Q", 4) + b"\xff\xfe{x")
    with pytest.raises(ValueError, match="this robot needs 2"):
        ActorPolicy.from_safetensors_bytes(data, expected_obs_dim=2)


def test_a_pickle_or_torch_save_file_is_named_as_such_not_as_truncated():
    import io
    import pickle
    buf = io.BytesIO()
    torch.save(policy_bytes()[1], buf)
    for data, what in ((pickle.dumps({"w": [1.0] * 100}), "Python pickle"), (buf.getvalue(), "zip archive"),
                       (b"\x00" * 8 + b"garbage" * 10, "no JSON header")):
        with pytest.raises(ValueError, match=f"not a safetensors file \\((it is a )?{what}"):
            ActorPolicy.from_safetensors_bytes(data)


def test_act_checks_shape_and_clips():
    policy, _, _ = policy_bytes()
    with pytest.raises(ValueError, match=r"\(B, 8\)"):
        policy.act(np.zeros((3, 2), np.float32))
    actions = policy.act(np.random.default_rng(0).normal(size=(50, 8)) * 10, deterministic=False)
    assert actions.shape == (50, 2) and np.all(np.abs(actions) <= 1.0)
    assert ACTOR_FORMAT == policy.metadata()["format"]


# --- the environments' part of a checkpoint -------------------------------------------------

def env_part(steps=3, rows=4):
    rng = np.random.default_rng(0)
    return ckpt.EnvSnapshot({"world": {"seed": 2**70}}, rng.uniform(-1, 1, (steps, rows, 2)), rng.normal(size=rows))


def test_env_snapshot_round_trip_is_exact(tmp_path):
    actor, critic, opt, gen = trained_learner()
    part = env_part()
    path = ckpt.save_checkpoint(tmp_path, 1, actor, critic, opt, gen, {"robot_steps": 1}, {}, env=part)
    record, tensors = ckpt.read_checkpoint(path, Actor(2), Critic(2))
    back = ckpt.env_snapshot(record, tensors)
    assert back.state == part.state                        # big ints (PCG64 states) survive JSON
    np.testing.assert_array_equal(back.actions, part.actions)
    np.testing.assert_array_equal(back.ep_return, part.ep_return)
    assert back.actions.dtype == back.ep_return.dtype == np.float64
    plain = ckpt.save_checkpoint(tmp_path, 2, actor, critic, opt, gen, {"robot_steps": 2}, {})
    assert ckpt.env_snapshot(*ckpt.read_checkpoint(plain, Actor(2), Critic(2))) is None


@pytest.mark.parametrize("mutate, match", [
    (lambda t: t.pop(ckpt.EP_RETURN_KEY), r"'env\.actions' without \['train\.ep_return'\]"),
    (lambda t: t.update({ckpt.ENV_ACTIONS_KEY: t[ckpt.ENV_ACTIONS_KEY].float()}), "dtype torch.float32, expected float64"),
    (lambda t: t.update({ckpt.ENV_ACTIONS_KEY: t[ckpt.ENV_ACTIONS_KEY][:, :3]}), r"shape \(T, 4, 2\)"),
    (lambda t: t[ckpt.EP_RETURN_KEY].__setitem__(0, float("inf")), "1-D and finite"),
])
def test_bad_env_tensors_are_rejected_by_name(tmp_path, mutate, match):
    actor, critic, opt, gen = trained_learner()
    tensors = ckpt.checkpoint_tensors(actor, critic, opt, gen)
    part = env_part()
    tensors[ckpt.ENV_ACTIONS_KEY] = torch.from_numpy(part.actions)
    tensors[ckpt.EP_RETURN_KEY] = torch.from_numpy(part.ep_return)
    mutate(tensors)
    with pytest.raises(ValueError, match=match):
        ckpt.validate_checkpoint_tensors(tensors, actor, critic, "x.safetensors")
