"""PyTorch interoperability (torch is optional: imported only here)."""

from __future__ import annotations

from typing import Any

import numpy as np

from deepig import _core
from deepig.policy import DEFAULT_CHANNELS, DEFAULT_HIDDEN, Policy


def actor_critic_module(
    in_height: int = 42,
    in_width: int = 42,
    hidden: int = DEFAULT_HIDDEN,
    channels: int = DEFAULT_CHANNELS,
) -> Any:
    """The classic PyTorch A3C ``ActorCritic`` (paper Fig. 4), untrained, with an LSTM of
    ``hidden`` units (the paper's: 256) and ``channels`` filters per convolution (the
    paper's: 32).

    ``forward(x, (hx, cx))`` returns ``(value, logits, (hx, cx))`` like the reference.
    """
    import torch.nn.functional as F
    from torch import nn

    specs = _core.nn_param_specs(in_height, in_width, hidden, channels)
    feature = specs[8][1][1]  # lstm.weight_ih: (4 * hidden, feature)

    class ActorCritic(nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.conv1 = nn.Conv2d(1, channels, 3, stride=2, padding=1)
            self.conv2 = nn.Conv2d(channels, channels, 3, stride=2, padding=1)
            self.conv3 = nn.Conv2d(channels, channels, 3, stride=2, padding=1)
            self.conv4 = nn.Conv2d(channels, channels, 3, stride=2, padding=1)
            self.lstm = nn.LSTMCell(feature, hidden)
            self.critic_linear = nn.Linear(hidden, 1)
            self.actor_linear = nn.Linear(hidden, 4)

        def forward(self, inputs: Any, state: Any) -> Any:
            x = F.elu(self.conv1(inputs))
            x = F.elu(self.conv2(x))
            x = F.elu(self.conv3(x))
            x = F.elu(self.conv4(x))
            x = x.reshape(x.shape[0], -1)
            hx, cx = self.lstm(x, state)
            return self.critic_linear(hx), self.actor_linear(hx), (hx, cx)

    return ActorCritic()


def policy_to_torch(policy: Any) -> Any:
    """A ``torch.nn.Module`` holding ``policy``'s trained weights (float32, eval mode)."""
    import torch

    if not isinstance(policy, Policy):
        raise TypeError(f"policy must be a deepig.Policy, got {type(policy).__name__}")

    module = actor_critic_module(
        policy.in_height, policy.in_width, policy.hidden, policy.channels
    )
    named = policy.named_params()
    state = module.state_dict()
    if list(state) != list(named):
        raise RuntimeError("parameter names differ between the C++ network and the torch module")
    module.load_state_dict({k: torch.from_numpy(np.ascontiguousarray(v)) for k, v in named.items()})
    return module.eval()
