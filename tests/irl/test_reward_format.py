"""The reward-network file format (policy_node.reward_model): one writer, one validator,
shared by the trainer's save_reward_net and the policy node's RewardModel."""
import numpy as np
import pytest

from irl_trainer.reward_net import init_reward_net, load_reward_net, save_reward_net
from policy_node.reward_arch import ARCHITECTURES, DEFAULT_ARCH
from policy_node.reward_model import (FORMAT, RewardModel, load_reward_model, parse_reward_weights,
                                      reward_weights_bytes, write_reward_file)


def _arrays(seed=0, arch=DEFAULT_ARCH):
    rng = np.random.default_rng(seed)
    return {k: rng.normal(size=s).astype(np.float32) for k, s in ARCHITECTURES[arch].tensor_shapes().items()}


def test_written_bytes_parse_back_with_metadata():
    arrays = _arrays()
    data = reward_weights_bytes(arrays, "navigation", "segmented", {"round": 2, "ppo_scale": 0.5})
    tensors, meta = parse_reward_weights(data, "x", expected_task="navigation")
    assert meta["format"] == FORMAT and meta["mode"] == "segmented"
    for k in arrays:
        np.testing.assert_array_equal(tensors[k], arrays[k])
    model = RewardModel.from_bytes(data)
    assert model.ppo_scale == 0.5 and model.extra["round"] == 2


@pytest.mark.parametrize("change,match", [
    (lambda a: a.update({"fc2.bias": np.array([np.nan], np.float32)}), r"'fc2\.bias' holds non-finite"),
    (lambda a: a.update({"fc1.weight": np.zeros((15, 4), np.float32)}), r"'fc1\.weight' has shape"),
    (lambda a: a.pop("fc1.bias"), r"missing tensor\(s\) \['fc1\.bias'\]"),
])
def test_writer_refuses_what_readers_refuse(change, match):
    arrays = _arrays()
    change(arrays)
    with pytest.raises(ValueError, match=match):
        reward_weights_bytes(arrays, "searching", "continuous")
    with pytest.raises(ValueError, match="task must be one of"):
        reward_weights_bytes(_arrays(), "sorting", "continuous")
    with pytest.raises(ValueError, match="extra is not a JSON object of finite values"):
        reward_weights_bytes(_arrays(), "searching", "continuous", {"x": float("inf")})


def test_atomic_write_leaves_only_the_file(tmp_path):
    path = write_reward_file(tmp_path / "sub" / "r.safetensors", _arrays(), "searching", "continuous")
    assert sorted(p.name for p in path.parent.iterdir()) == ["r.safetensors"]
    assert load_reward_model(path).task == "searching"


def test_trainer_file_is_what_the_policy_node_reads(tmp_path):
    net = init_reward_net(3)
    path = save_reward_net(net, tmp_path / "r.safetensors", "searching", "continuous", {"round": 1})
    x = np.random.default_rng(0).random((20, 5)).astype(np.float32)
    np.testing.assert_allclose(load_reward_model(path).reward(x), net.reward(x), rtol=1e-5, atol=1e-6)
    loaded, meta = load_reward_net(path)
    np.testing.assert_array_equal(loaded.reward(x), net.reward(x))
    assert meta["extra"] == '{"round": 1}'


def test_files_record_the_architecture_and_its_layer_sizes():
    for arch in ARCHITECTURES:
        tensors, meta = parse_reward_weights(reward_weights_bytes(_arrays(arch=arch), "navigation",
                                                                  "continuous", arch=arch))
        assert meta["architecture"] == arch
        assert meta["layer_sizes"] == ",".join(map(str, ARCHITECTURES[arch].layer_sizes))
        assert set(tensors) == set(ARCHITECTURES[arch].tensor_shapes())
    assert parse_reward_weights(reward_weights_bytes(_arrays(), "navigation", "continuous"))[1][
        "layer_sizes"] == "5,15,1"


def test_a_file_without_architecture_metadata_is_the_paper_network(tmp_path):
    """Files written before the architecture was recorded: format, task, mode, extra only."""
    from safetensors.numpy import save
    net = init_reward_net(6)
    arrays = {k: v.numpy() for k, v in net.state_dict().items()}
    old = save(arrays, metadata={"format": FORMAT, "task": "navigation", "mode": "continuous",
                                 "extra": '{"round": 0}'})
    model = RewardModel.from_bytes(old)
    assert model.arch.name == DEFAULT_ARCH
    x = np.random.default_rng(2).random((16, 5)).astype(np.float32)
    np.testing.assert_allclose(model.reward(x), net.reward(x), atol=1e-6)
    path = tmp_path / "old.safetensors"
    path.write_bytes(old)
    loaded, _ = load_reward_net(path)
    assert loaded.arch.name == DEFAULT_ARCH
    np.testing.assert_array_equal(loaded.reward(x), net.reward(x))


def _with_meta(arrays, **meta):
    from safetensors.numpy import save
    return save(arrays, metadata={"format": FORMAT, "task": "searching", "mode": "continuous",
                                  "extra": "{}", **meta})


@pytest.mark.parametrize("data,match", [
    (lambda: _with_meta(_arrays(), architecture="transformer", layer_sizes="5,15,1"),
     r"unknown reward architecture 'transformer', expected one of \('paper_mlp', "),
    (lambda: _with_meta(_arrays(), architecture="paper_mlp", layer_sizes="5,16,1"),
     r"metadata layer_sizes is '5,16,1', architecture 'paper_mlp' has '5,15,1'"),
    (lambda: _with_meta(_arrays(), architecture="paper_mlp"), r"metadata has no 'layer_sizes'"),
    (lambda: _with_meta(_arrays(), layer_sizes="5,15,1"), r"metadata has no 'architecture'"),
    (lambda: _with_meta(_arrays(), architecture="linear", layer_sizes="5,1"),
     r"unexpected tensor\(s\) \['fc2\.bias', 'fc2\.weight'\]"),
    (lambda: _with_meta(dict(_arrays(arch="linear"), **{"fc1.weight": np.zeros((1, 4), np.float32)}),
                        architecture="linear", layer_sizes="5,1"),
     r"tensor 'fc1\.weight' has shape \(1, 4\), expected \(1, 5\)"),
    (lambda: _with_meta(_arrays(), architecture="mlp_32_32", layer_sizes="5,32,32,1"),
     r"missing tensor\(s\) \['fc3\.bias', 'fc3\.weight'\]"),
    (lambda: _with_meta(dict(_arrays(arch="mlp_32_32"), **{"fc3.weight": np.full((1, 32), np.nan, np.float32)}),
                        architecture="mlp_32_32", layer_sizes="5,32,32,1"),
     r"tensor 'fc3\.weight' holds non-finite"),
])
def test_the_architecture_is_checked_against_the_tensors(data, match):
    with pytest.raises(ValueError, match=f"^pushed: {match}"):
        RewardModel.from_bytes(data(), source="pushed")


def test_the_writer_refuses_an_unknown_architecture_or_other_tensors():
    with pytest.raises(ValueError, match="unknown reward architecture 'transformer'"):
        reward_weights_bytes(_arrays(), "searching", "continuous", arch="transformer")
    with pytest.raises(ValueError, match=r"unexpected tensor\(s\) \['fc2\.bias', 'fc2\.weight'\]"):
        reward_weights_bytes(_arrays(), "searching", "continuous", arch="linear")
