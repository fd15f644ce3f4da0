"""State-only reward and discriminator networks for imitation's GAIL and AIRL.

swarm-irl's reward sees states and task flags only, never actions, and only the state
values of the paper's Table 2: (b0, b7) in searching, (D, theta) in navigation, normalised
by phi (Eq. 6). The peers get the same information: :class:`StateRewardNet` maps the
*arriving* observation s' to that normalised pair and feeds it to an MLP (imitation's
`build_mlp`, its default 32-unit hidden layer). In navigation the task flag (inside P) is a
function of D; in searching the find happens when LS0 or LS7 is bright, so the pair carries
it too. Using the pair (not all 8 searching sensors) also lets the project's EPIC metric
evaluate the learned reward on the same feature rows as swarm-irl's.

GAIL: the discriminator logit is StateRewardNet(s'). AIRL: f(s, s') = g(s') + gamma h(s') -
h(s) with g = StateRewardNet (the unshaped reward EPIC scores) and h imitation's
BasicPotentialMLP on the full observation (shaping only).
"""
from __future__ import annotations


import numpy as np
import torch as th
from gymnasium import spaces
from imitation.rewards.reward_nets import BasicPotentialMLP, RewardNet, ShapedRewardNet
from imitation.util.networks import build_mlp

from policy_node.irl_features import check_task, normalise_obs

PAIR_DIM = 2


def normalised_pair(task: str, obs: th.Tensor) -> th.Tensor:
    """policy_node.irl_features.normalise_obs on a tensor: obs (B, obs_dim) -> (B, 2) in [0, 1].
    Observations are data, not parameters: no gradient flows through the pair."""
    pair = normalise_obs(task, obs.detach().cpu().numpy())
    return th.as_tensor(pair, dtype=obs.dtype, device=obs.device)


class StateRewardNet(RewardNet):
    """r(s') = MLP(phi(s')): a state-only reward on the arriving state's Table 2 pair."""

    def __init__(self, observation_space: spaces.Box, action_space: spaces.Space, task: str,
                 hid_sizes: tuple[int, ...] = (32,)) -> None:
        super().__init__(observation_space, action_space, normalize_images=False)
        self.task = check_task(task)
        self.mlp = build_mlp(in_size=PAIR_DIM, hid_sizes=hid_sizes, squeeze_output=True)

    def forward(self, state: th.Tensor, action: th.Tensor, next_state: th.Tensor,
                done: th.Tensor) -> th.Tensor:
        return self.pair_reward(normalised_pair(self.task, next_state))

    def pair_reward(self, pair: th.Tensor) -> th.Tensor:
        """Reward of normalised (x1, x2) pairs (B, 2) -> (B,)."""
        return self.mlp(pair)

    def feature_reward(self, rows: np.ndarray) -> np.ndarray:
        """The reward of continuous Table 2 feature rows (B, 5), as irl_trainer.metrics
        expects: the arriving state's pair is columns 1 and 3."""
        with th.no_grad():
            pair = th.as_tensor(np.asarray(rows, dtype=np.float32)[:, [1, 3]])
            return self.pair_reward(pair).double().numpy()


def airl_reward_net(observation_space: spaces.Box, action_space: spaces.Space, task: str,
                    gamma: float, potential_hid_sizes: tuple[int, ...] = (32, 32)) -> ShapedRewardNet:
    """AIRL's f = g(s') + gamma h(s') - h(s); g (``.base``) is the state-only reward."""
    base = StateRewardNet(observation_space, action_space, task)
    potential = BasicPotentialMLP(observation_space, hid_sizes=potential_hid_sizes)
    return ShapedRewardNet(base, potential, discount_factor=gamma)
