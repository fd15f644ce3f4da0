"""Reward network: BCE separates two distributions, balanced batches, safetensors round trip."""
import numpy as np
import pytest
import torch
from safetensors.torch import save_file

from irl_trainer.reward_net import (RewardTrainConfig, bce_loss, discriminator_accuracy,
                                    init_reward_net, load_reward_net, save_reward_net,
                                    train_reward_net)


def _two_clouds(n_expert: int, n_training: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    expert = rng.normal(0.7, 0.08, size=(n_expert, 5)).clip(0, 1).astype(np.float32)
    training = rng.normal(0.3, 0.08, size=(n_training, 5)).clip(0, 1).astype(np.float32)
    return expert, training


def test_bce_loss_matches_definition():
    re, rt = torch.tensor([0.3, -1.0]), torch.tensor([2.0, 0.1])
    expected = (-torch.log(torch.sigmoid(re))).mean() + (-torch.log(1 - torch.sigmoid(rt))).mean()
    assert torch.allclose(bce_loss(re, rt), expected, atol=1e-6)


def test_training_separates_two_distributions_even_when_unbalanced():
    expert, training = _two_clouds(200, 4000)
    net = init_reward_net(seed=1)
    out = train_reward_net(net, expert, training, RewardTrainConfig(epochs=20), seed=0)
    assert out["holdout_accuracy"] > 0.95
    # balanced batches: the small expert set is not drowned, both classes are right.
    assert (net.reward(expert) > 0).mean() > 0.95
    assert (net.reward(training) < 0).mean() > 0.95
    assert net.reward(expert).mean() > net.reward(training).mean() + 1.0


def test_identical_distributions_stay_near_chance():
    rng = np.random.default_rng(3)
    x = rng.uniform(size=(4000, 5)).astype(np.float32)
    net = init_reward_net(seed=0)
    out = train_reward_net(net, x[:2000], x[2000:], RewardTrainConfig(epochs=5), seed=0)
    assert 0.4 < out["holdout_accuracy"] < 0.6


def test_init_is_seeded_and_does_not_touch_global_rng():
    torch.manual_seed(5)
    before = torch.rand(1)
    torch.manual_seed(5)
    a, b = init_reward_net(7), init_reward_net(7)
    after = torch.rand(1)
    assert torch.equal(before, after)
    for pa, pb in zip(a.parameters(), b.parameters()):
        assert torch.equal(pa, pb)


def test_safetensors_round_trip(tmp_path):
    net = init_reward_net(seed=2)
    path = save_reward_net(net, tmp_path / "r.safetensors", "navigation", "continuous", {"round": 1})
    loaded, meta = load_reward_net(path)
    x = np.random.default_rng(0).uniform(size=(32, 5)).astype(np.float32)
    np.testing.assert_array_equal(net.reward(x), loaded.reward(x))
    assert meta["task"] == "navigation" and meta["mode"] == "continuous"


def test_load_rejects_bad_files(tmp_path):
    with pytest.raises(FileNotFoundError, match="missing.safetensors"):
        load_reward_net(tmp_path / "missing.safetensors")
    junk = tmp_path / "junk.safetensors"
    junk.write_bytes(b"not a safetensors file")
    with pytest.raises(ValueError, match="junk.safetensors"):
        load_reward_net(junk)
    net = init_reward_net(0)
    bad = {k: v.clone() for k, v in net.state_dict().items()}
    bad["fc1.weight"][0, 0] = float("nan")
    nan_path = tmp_path / "nan.safetensors"
    save_file(bad, str(nan_path), metadata={"format": "swarm-irl-reward-net/1"})
    with pytest.raises(ValueError, match="'fc1.weight' holds non-finite"):
        load_reward_net(nan_path)
    wrong = {"fc1.weight": torch.zeros(3, 5), "fc1.bias": torch.zeros(15),
             "fc2.weight": torch.zeros(1, 15), "fc2.bias": torch.zeros(1)}
    wrong_path = tmp_path / "wrong.safetensors"
    save_file(wrong, str(wrong_path), metadata={"format": "swarm-irl-reward-net/1"})
    with pytest.raises(ValueError, match="shape"):
        load_reward_net(wrong_path)


def test_train_rejects_bad_features():
    net = init_reward_net(0)
    with pytest.raises(ValueError, match="expert features"):
        train_reward_net(net, np.zeros((10, 4)), np.zeros((10, 5)), RewardTrainConfig(), 0)
    with pytest.raises(ValueError, match="training features contains NaN"):
        train_reward_net(net, np.zeros((10, 5)), np.full((10, 5), np.nan), RewardTrainConfig(), 0)
    acc = discriminator_accuracy(net, np.zeros((3, 5), np.float32), np.zeros((3, 5), np.float32))
    assert acc == pytest.approx(0.5)


def _input_grad_norm(net, x: np.ndarray) -> float:
    t = torch.from_numpy(x).requires_grad_(True)
    (g,) = torch.autograd.grad(net(t).sum(), t)
    return float(g.pow(2).sum(dim=1).mean())


def test_r1_penalty_flattens_the_reward_at_expert_rows():
    from irl_trainer.reward_net import r1_penalty
    expert, training = _two_clouds(500, 500)
    cfg = RewardTrainConfig(epochs=20)
    plain, penalised = init_reward_net(1), init_reward_net(1)
    a = train_reward_net(plain, expert, training, cfg, seed=0)
    b = train_reward_net(penalised, expert, training, cfg, seed=0, grad_penalty=10.0)
    assert "r1_penalty" not in a and b["r1_penalty"] >= 0.0
    assert _input_grad_norm(penalised, expert) < 0.5 * _input_grad_norm(plain, expert)
    # the penalty is the squared input-gradient norm, differentiable in the weights
    x = torch.from_numpy(expert[:16])
    pen = r1_penalty(plain, x)
    assert pen.item() == pytest.approx(_input_grad_norm(plain, expert[:16]), rel=1e-5)
    pen.backward()
    assert plain.fc1.weight.grad is not None and plain.fc1.weight.grad.abs().sum() > 0


def test_the_round_methods_off_leave_training_bit_identical():
    expert, training = _two_clouds(300, 300)
    a, b = init_reward_net(4), init_reward_net(4)
    train_reward_net(a, expert, training, RewardTrainConfig(epochs=3), seed=2)
    train_reward_net(b, expert, training, RewardTrainConfig(epochs=3), seed=2, grad_penalty=0.0)
    for pa, pb in zip(a.parameters(), b.parameters()):
        assert torch.equal(pa, pb)


def test_round_method_arguments_are_checked():
    expert, training = _two_clouds(50, 50)
    with pytest.raises(ValueError, match="grad_penalty must be finite and >= 0"):
        train_reward_net(init_reward_net(0), expert, training, RewardTrainConfig(), 0, grad_penalty=-1.0)


def test_average_reward_nets_is_the_parameter_mean():
    from irl_trainer.reward_net import average_reward_nets
    nets = [init_reward_net(s) for s in (0, 1, 2)]
    avg = average_reward_nets(nets)
    for name, p in avg.state_dict().items():
        expected = sum(n.state_dict()[name] for n in nets) / 3
        assert torch.allclose(p, expected, atol=1e-7)
    one = average_reward_nets(nets[:1])
    assert one is not nets[0]
    for pa, pb in zip(one.parameters(), nets[0].parameters()):
        assert torch.equal(pa, pb)
    with pytest.raises(ValueError, match="at least one network"):
        average_reward_nets([])


def test_numpy_training_matches_autograd_and_adam():
    """The hand-written BCE gradient and Adam step (reward_net._fit_numpy) follow torch's
    autograd + torch.optim.Adam on the same batches to float32 precision."""
    from irl_trainer import reward_net as R
    expert, training = _two_clouds(500, 700)
    cfg = RewardTrainConfig(epochs=3, weight_decay=1e-3)
    fast = init_reward_net(seed=4)
    R._fit_numpy(fast, expert, training, cfg, np.random.default_rng(9), steps=60)
    ref = init_reward_net(seed=4)
    rng = np.random.default_rng(9)
    opt = torch.optim.Adam(ref.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    xe, xt = torch.from_numpy(expert), torch.from_numpy(training)
    for _ in range(60):
        ie = torch.from_numpy(rng.integers(0, len(xe), cfg.batch_size))
        it = torch.from_numpy(rng.integers(0, len(xt), cfg.batch_size))
        loss = bce_loss(ref(xe[ie]), ref(xt[it]))
        opt.zero_grad()
        loss.backward()
        opt.step()
    for (name, a), b in zip(fast.named_parameters(), ref.parameters()):
        assert torch.allclose(a, b, atol=2e-5), name


# ---------------------------------------------------------------- architectures (the registry)

from policy_node.reward_arch import ARCHITECTURES, DEFAULT_ARCH  # noqa: E402
from policy_node.reward_model import load_reward_model  # noqa: E402

OTHER_ARCHS = [name for name in ARCHITECTURES if name != DEFAULT_ARCH]


def test_every_registered_architecture_builds_its_file_layout():
    from irl_trainer.reward_net import build_reward_net
    assert DEFAULT_ARCH == "paper_mlp" and ARCHITECTURES[DEFAULT_ARCH].layer_sizes == (5, 15, 1)
    assert "linear" in ARCHITECTURES and ARCHITECTURES["linear"].layer_sizes == (5, 1)
    for name, arch in ARCHITECTURES.items():
        net = build_reward_net(name)
        assert net.arch is arch
        assert {k: tuple(v.shape) for k, v in net.state_dict().items()} == arch.tensor_shapes()
        assert net(torch.zeros(3, 5)).shape == (3,)
    with pytest.raises(ValueError, match=r"unknown reward architecture 'transformer'.*paper_mlp"):
        build_reward_net("transformer")


@pytest.mark.parametrize("arch", OTHER_ARCHS)
def test_a_non_default_network_trains_saves_and_runs_in_the_policy_nodes_numpy(arch, tmp_path):
    expert, training = _two_clouds(300, 600)
    net = init_reward_net(1, arch)
    out = train_reward_net(net, expert, training, RewardTrainConfig(epochs=30, batch_size=64, lr=1e-2), seed=0)
    assert out["holdout_accuracy"] > 0.95
    path = save_reward_net(net, tmp_path / "r.safetensors", "searching", "continuous", {"round": 1})
    x = np.random.default_rng(1).random((64, 5)).astype(np.float32)
    model = load_reward_model(path)
    assert model.arch.name == arch and model.meta["architecture"] == arch
    assert model.meta["layer_sizes"] == ",".join(map(str, ARCHITECTURES[arch].layer_sizes))
    np.testing.assert_allclose(model.reward(x), net.reward(x), rtol=0, atol=1e-5)
    loaded, _meta = load_reward_net(path)
    assert loaded.arch.name == arch
    np.testing.assert_array_equal(loaded.reward(x), net.reward(x))


@pytest.mark.parametrize("arch", list(ARCHITECTURES))
def test_numpy_training_of_each_architecture_matches_autograd(arch):
    """_fit_numpy's backward pass through any tanh MLP follows autograd + torch's Adam."""
    from irl_trainer import reward_net as R
    expert, training = _two_clouds(300, 400)
    cfg = RewardTrainConfig(weight_decay=1e-3)
    fast, ref = init_reward_net(2, arch), init_reward_net(2, arch)
    R._fit_numpy(fast, expert, training, cfg, np.random.default_rng(3), steps=40)
    with R.torch_threads(1):          # as train_reward_net runs it (2 contended threads: ~30x slower)
        R._fit_torch(ref, expert, training, cfg, np.random.default_rng(3), steps=40, grad_penalty=0.0)
    for (name, a), b in zip(fast.named_parameters(), ref.parameters()):
        assert torch.allclose(a, b, atol=2e-5), name


@pytest.mark.parametrize("arch", list(ARCHITECTURES))
def test_transition_means_of_each_architecture_equal_the_grid_of_rows(arch):
    """The split-first-layer path (TanhMLPRewardNet) and the generic one (RewardNet, the
    grid block by block) both give mean_j w_j R(s_i -> t_j) of explicit rows."""
    from irl_trainer.reward_net import RewardNet
    rng = np.random.default_rng(4)
    net = init_reward_net(5, arch)
    s, t = rng.random((7, 2)), np.concatenate([rng.random((9, 2)), rng.random((9, 1)) > 0.5], axis=1)
    w = rng.random(9)
    w /= w.sum()
    rows = np.concatenate([np.repeat(s, 9, axis=0)[:, [0]], np.tile(t[:, [0]], (7, 1)),
                           np.repeat(s, 9, axis=0)[:, [1]], np.tile(t[:, 1:], (7, 1))], axis=1)
    want = net.reward(rows).reshape(7, 9).astype(np.float64) @ w
    np.testing.assert_allclose(net.transition_means(s, t, w), want, atol=1e-5)
    np.testing.assert_allclose(RewardNet.transition_means(net, s, t, w), want, atol=1e-5)


def test_a_network_outside_the_mlp_family_trains_by_autograd_copies_and_is_not_saved(tmp_path):
    """The interface's generic paths: autograd training, copy, the grid's transition means
    (above); a file needs a registered architecture, which this one is not."""
    from irl_trainer.reward_net import RewardNet
    from policy_node.reward_arch import RewardArch

    class Squared(RewardNet):
        """R = fc1(x^2): not a tanh MLP."""

        def __init__(self):
            super().__init__(RewardArch("squared", (), "a test network"))
            self.fc1 = torch.nn.Linear(5, 1)

        def forward(self, x):
            return self.fc1(x * x).squeeze(-1)

    torch.manual_seed(0)
    net = Squared()
    expert, training = _two_clouds(300, 300)
    out = train_reward_net(net, expert, training, RewardTrainConfig(epochs=30, batch_size=64, lr=1e-2), seed=0)
    assert out["holdout_accuracy"] > 0.9 and "r1_penalty" not in out
    twin = net.copy()
    assert type(twin) is Squared and twin is not net
    with torch.no_grad():
        twin.fc1.weight.add_(1.0)
    assert not torch.equal(twin.fc1.weight, net.fc1.weight)
    with pytest.raises(ValueError, match="unknown reward architecture 'squared'"):
        save_reward_net(net, tmp_path / "r.safetensors", "navigation", "continuous")


def test_copies_are_independent_and_averages_keep_one_architecture():
    from irl_trainer.reward_net import average_reward_nets
    net = init_reward_net(0, "mlp_32_32")
    twin = net.copy()
    assert twin.arch == net.arch and twin is not net
    with torch.no_grad():
        twin.fc3.bias.add_(1.0)
    assert not torch.equal(twin.fc3.bias, net.fc3.bias)
    avg = average_reward_nets([net, twin])
    assert avg.arch.name == "mlp_32_32"
    assert torch.allclose(avg.fc3.bias, net.fc3.bias + 0.5)
    with pytest.raises(ValueError, match=r"different architectures \['linear', 'mlp_32_32'\]"):
        average_reward_nets([net, init_reward_net(0, "linear")])


def test_a_linear_reward_reads_as_one_weight_per_feature():
    net = init_reward_net(3, "linear")
    weights = net.feature_weights("navigation")
    assert list(weights) == ["D_prev", "D", "theta_prev", "theta", "flag", "bias"]
    x = np.eye(5, dtype=np.float32)
    np.testing.assert_allclose(net.reward(x) - weights["bias"], list(weights.values())[:5], atol=1e-6)
    with pytest.raises(ValueError, match="not linear in the features"):
        init_reward_net(3).feature_weights("navigation")
