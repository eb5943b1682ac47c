"""PyTorch definition of navrl's Q-networks (test and benchmark use only; navrl never runs Python).

Under this module, ``safetensors.torch.load_file`` + ``load_state_dict`` on a navrl
``online.safetensors`` reproduces navrl's outputs (see docs/PYTORCH.md, which carries a copy).
"""
import math

import torch
import torch.nn as nn
import torch.nn.functional as F


class NoisyLinear(nn.Module):
    """Factorised-Gaussian noisy linear layer (Fortunato et al. 2018), navrl's conventions:
    mu ~ U(+-1/sqrt(in)), sigma = sigma0/sqrt(in) for weights AND biases, noise f(x)=sgn(x)sqrt|x|.
    The noise vectors are non-persistent buffers: not part of the state_dict."""

    def __init__(self, inp, out, sigma0=0.5):
        super().__init__()
        self.in_features, self.out_features = inp, out
        self.weight_mu = nn.Parameter(torch.empty(out, inp))
        self.weight_sigma = nn.Parameter(torch.empty(out, inp))
        self.bias_mu = nn.Parameter(torch.empty(out))
        self.bias_sigma = nn.Parameter(torch.empty(out))
        self.register_buffer("epsilon_in", torch.zeros(inp), persistent=False)
        self.register_buffer("epsilon_out", torch.zeros(out), persistent=False)
        bound = 1.0 / math.sqrt(inp)
        with torch.no_grad():
            self.weight_mu.uniform_(-bound, bound)
            self.bias_mu.uniform_(-bound, bound)
            self.weight_sigma.fill_(sigma0 / math.sqrt(inp))
            self.bias_sigma.fill_(sigma0 / math.sqrt(inp))
        self.reset_noise()

    @staticmethod
    def _f(x):
        return x.sign() * x.abs().sqrt()

    def reset_noise(self):
        self.epsilon_in.copy_(self._f(torch.randn(self.in_features)))
        self.epsilon_out.copy_(self._f(torch.randn(self.out_features)))

    def forward(self, x, noisy=True):
        if not noisy:
            return F.linear(x, self.weight_mu, self.bias_mu)
        w = self.weight_mu + self.weight_sigma * torch.outer(self.epsilon_out, self.epsilon_in)
        b = self.bias_mu + self.bias_sigma * self.epsilon_out
        return F.linear(x, w, b)


class QNet(nn.Module):
    """Nature-DQN body + dueling heads. algo="d3qn": Q [B, A]; algo="rainbow": log p [B, A, atoms]."""

    def __init__(self, algo, in_channels=4, height=64, width=80, goal_features=0, actions=10,
                 hidden=512, atoms=51, sigma0=0.5, v_min=-10.0, v_max=10.0):
        super().__init__()
        self.algo, self.actions, self.goal_features = algo, actions, goal_features
        self.n = atoms if algo == "rainbow" else 1
        # The C51 support (Rainbow's q_values): not a parameter, so not in the state_dict.
        self.register_buffer("support", torch.linspace(v_min, v_max, atoms, dtype=torch.float64).float(), persistent=False)
        self.conv1 = nn.Conv2d(in_channels, 32, 8, stride=4)
        self.conv2 = nn.Conv2d(32, 64, 4, stride=2)
        self.conv3 = nn.Conv2d(64, 64, 3, stride=1)
        with torch.no_grad():
            feats = self._body(torch.zeros(1, in_channels, height, width)).shape[1]
        if algo == "rainbow":
            lin = lambda i, o: NoisyLinear(i, o, sigma0)
        else:
            lin = nn.Linear
        fin = feats + goal_features
        self.value = nn.Sequential(lin(fin, hidden), nn.ReLU(), lin(hidden, self.n))
        self.advantage = nn.Sequential(lin(fin, hidden), nn.ReLU(), lin(hidden, actions * self.n))

    def _body(self, x):
        x = F.relu(self.conv1(x))
        x = F.relu(self.conv2(x))
        x = F.relu(self.conv3(x))
        return x.flatten(1)

    @staticmethod
    def _stream(seq, x, noisy):
        for m in seq:
            x = m(x, noisy) if isinstance(m, NoisyLinear) else m(x)
        return x

    def reset_noise(self):
        for m in self.modules():
            if isinstance(m, NoisyLinear):
                m.reset_noise()

    def forward(self, obs, goals=None, noisy=True):
        x = self._body(obs)
        if self.goal_features:
            x = torch.cat([x, goals], dim=1)
        b = obs.shape[0]
        v = self._stream(self.value, x, noisy).view(b, 1, self.n)
        a = self._stream(self.advantage, x, noisy).view(b, self.actions, self.n)
        q = v + a - a.mean(dim=1, keepdim=True)  # dueling mean over ACTIONS
        if self.algo == "rainbow":
            return F.log_softmax(q, dim=2)
        return q.squeeze(2)

    @torch.no_grad()
    def q_values(self, obs, goals=None):
        """The Q-values navrl acts on in evaluation: mu weights only; Rainbow's are the
        expectation of the C51 distribution over the support."""
        out = self(obs, goals, noisy=False)
        if self.algo == "rainbow":
            return (out.exp() * self.support).sum(dim=2)
        return out


def loss_fn(net, out, actions, targets, weights):
    """Per-sample losses and the weighted-mean scalar navrl minimises."""
    idx = torch.arange(out.shape[0])
    if net.algo == "rainbow":
        per = -(targets * out[idx, actions]).sum(dim=1)
    else:
        per = F.smooth_l1_loss(out[idx, actions], targets, reduction="none")
    return per, (weights * per).mean()
