"""Golden tests of the C++ MR-A3C network against the classic PyTorch A3C.

The reference is ikostrikov/pytorch-a3c (model.py: ActorCritic, weights_init,
normalized_columns_initializer; train.py: the loss), rebuilt here in float64. The C++ side
runs in float32, so the tolerances are float32's: the same forward outputs, rollout loss,
every parameter gradient (BPTT through the LSTM over 20 steps for 3 robots), Adam steps and
gradient clipping.
"""

import math

import numpy as np
import pytest

torch = pytest.importorskip(
    "torch", reason="the golden tests compare against PyTorch (pip install torch)"
)
nn = torch.nn
F = torch.nn.functional

from deepig import _core  # noqa: E402

H = W = 42
HIDDEN = 256
ACTIONS = 4


# ---------------------------------------------------------------------------------------
# The reference (ikostrikov/pytorch-a3c model.py).
def normalized_columns_initializer(weights, std=1.0):
    out = torch.randn(weights.size())
    out *= std / torch.sqrt(out.pow(2).sum(1, keepdim=True))
    return out


def weights_init(m):
    classname = m.__class__.__name__
    if classname.find("Conv") != -1:
        weight_shape = list(m.weight.data.size())
        fan_in = np.prod(weight_shape[1:4])
        fan_out = np.prod(weight_shape[2:4]) * weight_shape[0]
        w_bound = np.sqrt(6.0 / (fan_in + fan_out))
        m.weight.data.uniform_(-w_bound, w_bound)
        m.bias.data.fill_(0)
    elif classname.find("Linear") != -1:
        weight_shape = list(m.weight.data.size())
        fan_in = weight_shape[1]
        fan_out = weight_shape[0]
        w_bound = np.sqrt(6.0 / (fan_in + fan_out))
        m.weight.data.uniform_(-w_bound, w_bound)
        m.bias.data.fill_(0)


class ActorCritic(nn.Module):
    def __init__(self, num_inputs=1, num_outputs=ACTIONS, reference_init=False):
        super().__init__()
        self.conv1 = nn.Conv2d(num_inputs, 32, 3, stride=2, padding=1)
        self.conv2 = nn.Conv2d(32, 32, 3, stride=2, padding=1)
        self.conv3 = nn.Conv2d(32, 32, 3, stride=2, padding=1)
        self.conv4 = nn.Conv2d(32, 32, 3, stride=2, padding=1)
        self.lstm = nn.LSTMCell(32 * 3 * 3, 256)
        self.critic_linear = nn.Linear(256, 1)
        self.actor_linear = nn.Linear(256, num_outputs)
        if reference_init:
            self.apply(weights_init)
            self.actor_linear.weight.data = normalized_columns_initializer(
                self.actor_linear.weight.data, 0.01
            )
            self.actor_linear.bias.data.fill_(0)
            self.critic_linear.weight.data = normalized_columns_initializer(
                self.critic_linear.weight.data, 1.0
            )
            self.critic_linear.bias.data.fill_(0)
            self.lstm.bias_ih.data.fill_(0)
            self.lstm.bias_hh.data.fill_(0)

    def forward(self, inputs):
        inputs, (hx, cx) = inputs
        x = F.elu(self.conv1(inputs))
        x = F.elu(self.conv2(x))
        x = F.elu(self.conv3(x))
        x = F.elu(self.conv4(x))
        x = x.view(-1, 32 * 3 * 3)
        hx, cx = self.lstm(x, (hx, cx))
        x = hx
        return self.critic_linear(x), self.actor_linear(x), (hx, cx)


def reference_loss(
    model,
    obs,
    h0,
    c0,
    actions,
    rewards,
    done,
    gamma,
    gae_lambda,
    value_coef,
    entropy_coef,
    collision_penalty=1.0,
):
    """ikostrikov train.py's loss for a batch of robots (each its own loss, summed),
    rewards clipped to [-max(1, collision_penalty), 1] (docs/semantics.md)."""
    steps, batch = actions.shape
    hx, cx = h0, c0
    values, log_probs, entropies, all_log_probs = [], [], [], []
    for t in range(steps):
        value, logit, (hx, cx) = model((obs[t], (hx, cx)))
        prob = F.softmax(logit, dim=-1)
        log_prob = F.log_softmax(logit, dim=-1)
        entropy = -(log_prob * prob).sum(1, keepdim=True)
        entropies.append(entropy)
        all_log_probs.append(log_prob)
        log_probs.append(log_prob.gather(1, actions[t].view(-1, 1)))
        values.append(value)
    R = torch.zeros(batch, 1, dtype=obs.dtype)
    if not done:
        value, _, _ = model((obs[steps], (hx, cx)))
        R = value.detach()
    values.append(R)
    clipped = rewards.clamp(-max(1.0, collision_penalty), 1)
    policy_loss = 0
    value_loss = 0
    gae = torch.zeros(batch, 1, dtype=obs.dtype)
    for i in reversed(range(steps)):
        r = clipped[i].view(-1, 1)
        R = gamma * R + r
        advantage = R - values[i]
        value_loss = value_loss + 0.5 * advantage.pow(2)
        delta_t = r + gamma * values[i + 1] - values[i]
        gae = gae * gamma * gae_lambda + delta_t
        policy_loss = policy_loss - log_probs[i] * gae.detach() - entropy_coef * entropies[i]
    loss = (policy_loss + value_coef * value_loss).sum()
    return loss, torch.cat(values[:steps], 1).T, torch.stack(all_log_probs)


# ---------------------------------------------------------------------------------------
def split(flat, specs):
    out, offset = {}, 0
    for name, shape in specs:
        n = int(np.prod(shape))
        out[name] = np.asarray(flat[offset : offset + n]).reshape(shape)
        offset += n
    assert offset == len(flat)
    return out


def flatten(tensors, specs):
    return np.concatenate([np.asarray(tensors[name]).reshape(-1) for name, _ in specs])


def torch_model(flat, specs, dtype=torch.float64):
    model = ActorCritic().to(dtype)
    state = {k: torch.tensor(v, dtype=dtype) for k, v in split(flat, specs).items()}
    model.load_state_dict(state, strict=True)
    return model


@pytest.fixture(scope="module")
def specs():
    return _core.nn_param_specs()


def perturbed_params(seed, specs):
    """Initial parameters made less special: non-zero biases, a policy far from uniform."""
    rng = np.random.default_rng(seed)
    p = split(_core.nn_init(seed), specs)
    for name in p:
        if name.endswith("bias") or name.startswith("lstm.bias"):
            p[name] = rng.uniform(-0.1, 0.1, p[name].shape)
    p["actor_linear.weight"] = p["actor_linear.weight"] * 1000.0
    return flatten(p, specs).astype(np.float32)


def rel_norm(a, b):
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-30))


# ---------------------------------------------------------------------------------------
def test_param_specs_match_the_module(specs):
    ref = [(name, tuple(p.shape)) for name, p in ActorCritic().named_parameters()]
    assert [(n, tuple(s)) for n, s in specs] == ref
    assert len(_core.nn_init(0)) == sum(int(np.prod(s)) for _, s in specs)
    # Another input size changes only lstm.weight_ih (84 x 84 -> 6 x 6 after the convs).
    big = dict(_core.nn_param_specs(84, 84))
    assert big["lstm.weight_ih"] == (1024, 32 * 6 * 6)


def test_initialisation_matches_the_reference(specs):
    p = split(_core.nn_init(7), specs)
    assert np.array_equal(_core.nn_init(7), _core.nn_init(7))
    assert not np.array_equal(_core.nn_init(7), _core.nn_init(8))
    torch.manual_seed(0)
    ref = {k: v.detach().numpy() for k, v in ActorCritic(reference_init=True).state_dict().items()}
    for name, shape in specs:
        w = p[name].astype(np.float64)
        assert w.shape == tuple(shape)
        if len(shape) == 1:
            assert np.all(w == 0), name
            continue
        if name.startswith("conv"):
            fan_in = shape[1] * shape[2] * shape[3]
            fan_out = shape[0] * shape[2] * shape[3]
            bound = math.sqrt(6.0 / (fan_in + fan_out))
            assert np.abs(w).max() <= bound, name
            assert np.abs(w).max() > 0.95 * bound, name
        elif name.startswith("lstm"):
            assert np.abs(w).max() <= 1 / math.sqrt(HIDDEN), name
        elif name == "actor_linear.weight":
            np.testing.assert_allclose(np.linalg.norm(w, axis=1), 0.01, rtol=1e-5)
        elif name == "critic_linear.weight":
            np.testing.assert_allclose(np.linalg.norm(w, axis=1), 1.0, rtol=1e-5)
        # Same distribution as the reference: means ~0 and matching spreads.
        assert abs(w.mean()) < 0.2 * w.std() + 1e-12, name
        tol = 0.15 if w.size < 1000 else 0.05
        assert abs(w.std() / ref[name].std() - 1.0) < tol, name


@pytest.mark.parametrize("perturbed", [False, True])
def test_forward_matches_torch(specs, perturbed):
    params = perturbed_params(3, specs) if perturbed else _core.nn_init(3)
    rng = np.random.default_rng(1)
    batch = 5
    obs = rng.uniform(0, 1, (batch, 1, H, W)).astype(np.float32)
    h = rng.uniform(-0.5, 0.5, (batch, HIDDEN)).astype(np.float32)
    c = rng.uniform(-1, 1, (batch, HIDDEN)).astype(np.float32)
    value, log_probs, h_out, c_out = _core.nn_forward(params, obs, h, c)
    model = torch_model(params, specs)
    with torch.no_grad():
        rv, rlogit, (rh, rc) = model(
            (
                torch.tensor(obs, dtype=torch.float64),
                (torch.tensor(h, dtype=torch.float64), torch.tensor(c, dtype=torch.float64)),
            )
        )
        rlp = F.log_softmax(rlogit, -1)
    assert value.shape == (batch,) and log_probs.shape == (batch, ACTIONS)
    np.testing.assert_allclose(value, rv[:, 0].numpy(), rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(log_probs, rlp.numpy(), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(h_out, rh.numpy(), rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(c_out, rc.numpy(), rtol=1e-4, atol=1e-6)
    if perturbed:  # the policy is far from uniform, so the log-probs are a real check
        assert np.ptp(log_probs) > 1.0


HYPER = dict(gamma=0.7, gae_lambda=1.0, value_coef=0.5, entropy_coef=0.01)
STEPS, ROBOTS = 20, 3


def rollout_inputs(seed):
    rng = np.random.default_rng(seed)
    obs = rng.uniform(0, 1, (STEPS + 1, ROBOTS, 1, H, W)).astype(np.float32)
    h0 = rng.uniform(-0.3, 0.3, (ROBOTS, HIDDEN)).astype(np.float32)
    c0 = rng.uniform(-0.5, 0.5, (ROBOTS, HIDDEN)).astype(np.float32)
    actions = rng.integers(0, ACTIONS, (STEPS, ROBOTS))
    rewards = rng.uniform(-2.0, 2.0, (STEPS, ROBOTS)).astype(np.float32)  # some get clipped
    return obs, h0, c0, actions, rewards


def reference_rollout(params, specs, obs, h0, c0, actions, rewards, done, hyper):
    model = torch_model(params, specs)
    loss, values, log_probs = reference_loss(
        model,
        torch.tensor(obs, dtype=torch.float64),
        torch.tensor(h0, dtype=torch.float64),
        torch.tensor(c0, dtype=torch.float64),
        torch.tensor(actions, dtype=torch.int64),
        torch.tensor(rewards, dtype=torch.float64),
        done,
        **hyper,
    )
    model.zero_grad()
    loss.backward()
    grads = {name: p.grad.numpy().copy() for name, p in model.named_parameters()}
    return float(loss.detach()), grads, values.detach().numpy(), log_probs.detach().numpy()


@pytest.mark.parametrize("done", [False, True])
@pytest.mark.parametrize("perturbed", [False, True])
def test_rollout_loss_and_gradients_match_torch(specs, done, perturbed):
    params = perturbed_params(11, specs) if perturbed else _core.nn_init(11)
    obs, h0, c0, actions, rewards = rollout_inputs(5)
    # Perturbed: a collision penalty of 1.5 widens the clip to [-1.5, 1] (rewards are
    # drawn in [-2, 2], so both clips bite).
    hyper = dict(HYPER, gae_lambda=0.95, collision_penalty=1.5) if perturbed else HYPER
    loss, grads, values, log_probs = _core.nn_rollout_loss_and_grad(
        params, obs if not done else obs[:STEPS], h0, c0, actions, rewards, done, **hyper
    )
    ref_loss, ref_grads, ref_values, ref_log_probs = reference_rollout(
        params, specs, obs, h0, c0, actions, rewards, done, hyper
    )
    assert grads.shape == params.shape and grads.dtype == np.float32
    assert values.shape == (STEPS, ROBOTS) and log_probs.shape == (STEPS, ROBOTS, ACTIONS)
    np.testing.assert_allclose(values, ref_values, rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(log_probs, ref_log_probs, rtol=1e-5, atol=1e-6)
    assert loss == pytest.approx(ref_loss, rel=1e-5, abs=1e-6)
    g = split(grads, specs)
    for name, _ in specs:
        ref = ref_grads[name]
        assert np.linalg.norm(ref) > 0, name
        err = rel_norm(g[name], ref)
        assert err <= 1e-4, f"{name}: ||g_cpp - g_torch|| / ||g_torch|| = {err:.2e}"
        np.testing.assert_allclose(
            g[name], ref, rtol=1e-3, atol=1e-5 * np.abs(ref).max(), err_msg=name
        )
    # With done=True the obs after the rollout is ignored: passing it changes nothing.
    if done:
        again = _core.nn_rollout_loss_and_grad(params, obs, h0, c0, actions, rewards, True, **hyper)
        assert again[0] == loss
        np.testing.assert_array_equal(again[1], grads)


def test_adam_matches_torch(specs):
    params = perturbed_params(2, specs)
    obs, h0, c0, actions, rewards = rollout_inputs(9)
    _, grads, _, _ = _core.nn_rollout_loss_and_grad(
        params, obs, h0, c0, actions, rewards, False, **HYPER
    )
    model = torch_model(params, specs, dtype=torch.float32)
    named = dict(model.named_parameters())
    opt = torch.optim.Adam(model.parameters(), lr=1e-4, betas=(0.9, 0.999), eps=1e-8)
    p, m, v, step = params.copy(), np.zeros_like(params), np.zeros_like(params), 0
    for k in range(3):
        g = grads * (1.0 + 0.5 * k) * (-1) ** k  # a different gradient every step
        p, m, v, step = _core.nn_adam_step(
            p, g, m, v, step, lr=1e-4, beta1=0.9, beta2=0.999, eps=1e-8
        )
        gs = split(g.astype(np.float32), specs)
        for name, t in named.items():
            t.grad = torch.tensor(gs[name])
        opt.step()
        assert step == k + 1
        if k in (0, 2):  # after 1 and after 3 steps
            ref = flatten({n: t.detach().numpy() for n, t in named.items()}, specs)
            ref_m = flatten({n: opt.state[t]["exp_avg"].numpy() for n, t in named.items()}, specs)
            ref_v = flatten(
                {n: opt.state[t]["exp_avg_sq"].numpy() for n, t in named.items()}, specs
            )
            # Compare the total update (each parameter moves by about lr per step).
            np.testing.assert_allclose(p - params, ref - params, rtol=1e-4, atol=1e-10)
            np.testing.assert_allclose(m, ref_m, rtol=1e-5, atol=1e-12)
            np.testing.assert_allclose(v, ref_v, rtol=1e-5, atol=1e-16)
            assert int(opt.state[named["conv1.weight"]]["step"]) == step


def test_clip_grad_norm_matches_torch(specs):
    params = perturbed_params(4, specs)
    obs, h0, c0, actions, rewards = rollout_inputs(4)
    _, grads, _, _ = _core.nn_rollout_loss_and_grad(
        params, obs, h0, c0, actions, rewards, False, **HYPER
    )
    big = (grads * (1000.0 / np.linalg.norm(grads.astype(np.float64)))).astype(np.float32)
    clipped, norm = _core.nn_clip_grad_norm(big, 50.0)
    model = torch_model(params, specs, dtype=torch.float32)
    named = dict(model.named_parameters())
    gs = split(big, specs)
    for name, t in named.items():
        t.grad = torch.tensor(gs[name])
    ref_norm = torch.nn.utils.clip_grad_norm_(model.parameters(), max_norm=50)
    ref = flatten({n: t.grad.numpy() for n, t in named.items()}, specs)
    assert norm == pytest.approx(float(ref_norm), rel=1e-5)
    assert norm == pytest.approx(np.linalg.norm(big.astype(np.float64)), rel=1e-6)
    np.testing.assert_allclose(clipped, ref, rtol=1e-5, atol=1e-9)
    assert np.linalg.norm(clipped.astype(np.float64)) == pytest.approx(50.0, rel=1e-5)
    # Below max_norm: returned unchanged.
    small = big * (10.0 / 1000.0)
    same, n2 = _core.nn_clip_grad_norm(small, 50.0)
    np.testing.assert_array_equal(same, small)
    assert n2 == pytest.approx(np.linalg.norm(small.astype(np.float64)), rel=1e-6)


# ---------------------------------------------------------------------------------------
def test_bad_inputs_raise_clear_errors(specs):
    params = _core.nn_init(0)
    obs = np.zeros((2, 1, H, W), np.float32)
    h = np.zeros((2, HIDDEN), np.float32)
    with pytest.raises(ValueError, match=r"params has 588452 values; the network has 588453"):
        _core.nn_forward(params[:-1], obs, h, h)
    with pytest.raises(ValueError, match=r"obs must have shape \(B, 1, H, W\)"):
        _core.nn_forward(params, obs[:, 0], h, h)
    with pytest.raises(ValueError, match=r"h must have shape \(B, hidden\) = \(2, hidden\)"):
        _core.nn_forward(params, obs, h[:1], h)
    with pytest.raises(ValueError, match=r"c must have shape \(2, 256\)"):
        _core.nn_forward(params, obs, h, h[:, :255])
    # h's width selects the LSTM's size. One unit fewer removes, by hand, 4 gate rows of
    # weight_ih (4 x 288) and of weight_hh (4 x 256), the 4 x 255 entries of its weight_hh
    # column, 4 + 4 biases and its 1 + 4 head weights: 588453 - 4 (288 + 256 + 255 + 2) - 5.
    with pytest.raises(ValueError, match="params has 588453 values; the network has 585244"):
        _core.nn_forward(params, obs, h[:, :255], h[:, :255])
    with pytest.raises(ValueError, match=r"hidden in \[1, 1024\]"):
        _core.nn_forward(params, obs, np.zeros((2, 1025), np.float32), h)
    with pytest.raises(ValueError, match="params has 588453 values; the network has 1473189"):
        _core.nn_forward(params, np.zeros((2, 1, 84, 84), np.float32), h, h)
    with pytest.raises(TypeError, match="obs must hold real numbers"):
        _core.nn_forward(params, np.full((2, 1, H, W), "x"), h, h)

    ro = np.zeros((3, 2, 1, H, W), np.float32)
    acts = np.zeros((3, 2), np.int64)
    rew = np.zeros((3, 2), np.float32)
    with pytest.raises(ValueError, match=r"obs must have shape \(T \+ 1, B, 1, H, W\) = \(4, 2"):
        _core.nn_rollout_loss_and_grad(params, ro, h, h, acts, rew, False)
    _core.nn_rollout_loss_and_grad(params, ro, h, h, acts, rew, True)  # T obs are enough
    with pytest.raises(ValueError, match="not a valid action"):
        _core.nn_rollout_loss_and_grad(params, ro, h, h, acts + 4, rew, True)
    with pytest.raises(ValueError, match=r"rewards must have shape \(3, 2\)"):
        _core.nn_rollout_loss_and_grad(params, ro, h, h, acts, rew[:2], True)
    with pytest.raises(ValueError, match="rewards contains NaN"):
        _core.nn_rollout_loss_and_grad(params, ro, h, h, acts, rew + np.nan, True)
    with pytest.raises(ValueError, match=r"actions must be an array of shape \(T, B\)"):
        _core.nn_rollout_loss_and_grad(params, ro, h, h, acts[0], rew, True)
    with pytest.raises(ValueError, match="gamma must be in"):
        _core.nn_rollout_loss_and_grad(params, ro, h, h, acts, rew, True, gamma=1.5)

    z = np.zeros_like(params)
    with pytest.raises(ValueError, match="grads must have shape"):
        _core.nn_adam_step(params, z[:5], z, z, 0)
    with pytest.raises(ValueError, match="step must be >= 0"):
        _core.nn_adam_step(params, z, z, z, -1)
    with pytest.raises(ValueError, match="max_norm must be"):
        _core.nn_clip_grad_norm(z, 0.0)
    with pytest.raises(ValueError, match="seed must be in"):
        _core.nn_init(-1)
