"""An independent check of the MR-A3C learner beyond one rollout's loss and gradient.

``test_nn_golden.py`` pins one rollout's loss and gradient to PyTorch. This file checks
what happens around it, from outside the C++ code:

* the Python replica of the C++ random streams (xoshiro256** / SplitMix64 and the
  worker's seed derivation) lets a ``GradientWorker``'s rollouts be replayed step by
  step with the real environment (``deepig.World``) and a PyTorch copy of the network:
  its gradients and losses must equal the textbook A3C loop's (bootstrap V(s_T) at a
  rollout end inside an episode, 0 at truncation; LSTM state carried across rollouts of
  an episode and zeroed at its end; reward r_t credited to a_t; a new episode after
  truncation). Each of those rules is also broken on purpose in the replay, and each
  broken variant must disagree with the worker, so the comparison can tell;
* the trainer (one thread) is exactly a GradientWorker plus Adam, update by update;
* the worker's and the policy's action samples follow the softmax (chi-square);
* on a fixed field of a 2 x 3 grid, where exhaustive search gives the optimal expected
  discounted return, a short training run reaches it.
"""

from __future__ import annotations

import copy
import itertools
from functools import cache

import deepig
import numpy as np
import pytest
from deepig import _core

torch = pytest.importorskip("torch", reason="the replay runs the network in PyTorch")
F = torch.nn.functional

# --------------------------------------------------------------------------------------
# The C++ random streams (cpp/deepig/common/rng.cc) in Python.

M64 = (1 << 64) - 1


def splitmix64(state: int) -> tuple[int, int]:
    """(new state, output) of one SplitMix64 step."""
    state = (state + 0x9E3779B97F4A7C15) & M64
    z = state
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & M64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & M64
    return state, z ^ (z >> 31)


def _rotl(x: int, k: int) -> int:
    return ((x << k) | (x >> (64 - k))) & M64


class Rng:
    """xoshiro256** seeded through SplitMix64, as deepig::Rng."""

    def __init__(self, seed: int) -> None:
        sm, self.s = seed & M64, []
        for _ in range(4):
            sm, v = splitmix64(sm)
            self.s.append(v)

    def next_u64(self) -> int:
        s = self.s
        result = (_rotl((s[1] * 5) & M64, 7) * 9) & M64
        t = (s[1] << 17) & M64
        s[2] ^= s[0]
        s[3] ^= s[1]
        s[1] ^= s[2]
        s[0] ^= s[3]
        s[2] ^= t
        s[3] = _rotl(s[3], 45)
        return result

    def uniform(self) -> float:
        return (self.next_u64() >> 11) * 2.0**-53


def worker_world_seed(seed: int, index: int, unit: int) -> int:
    """The config seed of unit ``unit`` of GradientWorker ``index`` (gradient_worker.cc)."""
    return splitmix64((seed + 0x5851F42D4C957F2D * (index * 65537 + unit + 1)) & M64)[1]


def worker_action_seed(seed: int, index: int) -> int:
    """The seed of GradientWorker ``index``'s action-sampling stream."""
    return splitmix64((seed * 0x9E3779B97F4A7C15 + index + 1) & M64)[1]


def sample_inverse_cdf(log_probs: np.ndarray, u: float) -> int:
    """Inverse-CDF sampling on the float32 log-probabilities, in double."""
    cumulative = 0.0
    for a in range(len(log_probs) - 1):
        cumulative += float(np.exp(np.float64(log_probs[a])))
        if u < cumulative:
            return a
    return len(log_probs) - 1


def test_python_rng_replica_reproduces_the_cpp_streams():
    """nn_init draws conv1.weight from Rng(Rng(seed).next_u64()): the replica must agree."""
    for seed in (0, 7, 2**63 + 5):
        params = deepig.nn_init(seed, 6, 6)
        master = Rng(seed)
        rng = Rng(master.next_u64())
        bound = np.sqrt(6.0 / (9 + 32 * 9))
        ours = np.array([np.float32(-bound + 2 * bound * rng.uniform()) for _ in range(288)])
        np.testing.assert_array_equal(ours, params[:288])


# --------------------------------------------------------------------------------------
# Network parameters in PyTorch.


def _module(flat: np.ndarray, h: int, w: int, hidden: int = 256, channels: int = 32):
    from deepig.torch_compat import actor_critic_module

    module = actor_critic_module(h, w, hidden, channels)
    state, offset = {}, 0
    for name, shape in deepig.nn_param_specs(h, w, hidden, channels):
        size = int(np.prod(shape))
        state[name] = torch.from_numpy(np.array(flat[offset : offset + size]).reshape(shape))
        offset += size
    module.load_state_dict(state)
    return module


def _named_slices(h: int, w: int, hidden: int = 256, channels: int = 32) -> dict[str, slice]:
    out, offset = {}, 0
    for name, shape in deepig.nn_param_specs(h, w, hidden, channels):
        size = int(np.prod(shape))
        out[name] = slice(offset, offset + size)
        offset += size
    return out


def _lively_params(
    seed: int, h: int, w: int, hidden: int = 256, channels: int = 32
) -> np.ndarray:
    """nn_init plus noise: a non-uniform policy, a sizeable value and a busy LSTM."""
    p = deepig.nn_init(seed, h, w, hidden, channels).astype(np.float64)
    rng = np.random.default_rng(seed)
    p += rng.normal(0.0, 0.05, p.shape)
    sl = _named_slices(h, w, hidden, channels)
    p[sl["actor_linear.weight"]] *= 30.0  # logits of order 1
    p[sl["critic_linear.bias"]] = 0.3
    return p.astype(np.float32)


# --------------------------------------------------------------------------------------
# 1b. Replaying GradientWorker rollouts.


MOVES = [(-1, 0), (0, -1), (1, 0), (0, 1)]


def shield_sampled(
    world, log_probs: np.ndarray, actions: np.ndarray, rng: Rng, rule: str = "intent"
) -> np.ndarray:
    """The collision shield (docs/semantics.md) for sampled actions, drawing a
    replacement from ``rng`` as the C++ worker draws it from its action stream. ``rule``:
    a robot gives way to the cells the lower-indexed robots move to ("intent") or to
    every cell they can reach ("positions")."""
    cfg = world.config
    pos = np.asarray(world.positions)

    def target(m: int, a: int) -> tuple[int, int]:
        r, c = int(pos[m, 0]) + MOVES[a][0], int(pos[m, 1]) + MOVES[a][1]
        if 0 <= r < cfg.rows and 0 <= c < cfg.cols:
            return (r, c)
        return (int(pos[m, 0]), int(pos[m, 1]))

    def clear(cell, claimed) -> bool:
        return all(cfg.delta * np.hypot(cell[0] - q[0], cell[1] - q[1]) > cfg.eta for q in claimed)

    out = np.array(actions, dtype=np.int64)
    claimed: list = []
    for m in range(len(out)):
        if not clear(target(m, out[m]), claimed):
            ok = [a for a in range(4) if clear(target(m, a), claimed)]
            if ok:
                p = [float(np.exp(np.float64(log_probs[m, a]))) for a in ok]
                u = rng.uniform() * sum(p)
                cumulative, chosen = 0.0, ok[-1]
                for a, pa in zip(ok, p):
                    cumulative += pa
                    if u < cumulative:
                        chosen = a
                        break
                out[m] = chosen
        if rule == "intent":
            claimed.append(target(m, out[m]))
        else:
            claimed.extend(target(m, a) for a in range(4))
    return out


def safe_moves(world, moves=None) -> np.ndarray:
    """[robots x 4]: a move is safe when its cell is beyond the collision distance of every
    cell another robot can reach this step or, given ``moves`` (the "moves" rule), of the
    cells the other robots move to (docs/training.md, "Learned avoidance")."""
    cfg = world.config
    pos = np.asarray(world.positions)
    n = len(pos)

    def target(m: int, a: int) -> tuple[int, int]:
        r, c = int(pos[m, 0]) + MOVES[a][0], int(pos[m, 1]) + MOVES[a][1]
        if 0 <= r < cfg.rows and 0 <= c < cfg.cols:
            return (r, c)
        return (int(pos[m, 0]), int(pos[m, 1]))

    safe = np.ones((n, 4), dtype=bool)
    for m in range(n):
        for a in range(4):
            cell = target(m, a)
            for k in range(n):
                if k == m:
                    continue
                for b in range(4) if moves is None else [int(moves[k])]:
                    q = target(k, b)
                    if cfg.delta * np.hypot(cell[0] - q[0], cell[1] - q[1]) <= cfg.eta:
                        safe[m, a] = False
    return safe


class Replay:
    """A Python GradientWorker: the same worlds, action stream and network (in torch)."""

    def __init__(
        self,
        config,
        seed: int,
        index: int,
        units: int,
        tmax: int,
        params,
        shield=False,
        shield_penalty=0.0,
        shield_rule="intent",
        avoidance_coef=0.0,
        avoidance_rule="reachable",
        hidden=256,
        channels=32,
        **hyper,
    ):
        self.config, self.units, self.tmax, self.hidden = config, units, tmax, hidden
        self.avoidance_coef, self.avoidance_rule = avoidance_coef, avoidance_rule
        self.shield, self.shield_penalty = shield, shield_penalty
        self.shield_rule = shield_rule
        self.n = config.num_robots
        self.batch = units * self.n
        self.h_in, self.w_in = config.obs_height, config.obs_width
        self.hyper = dict(gamma=0.7, gae_lambda=1.0, value_coef=0.5, entropy_coef=0.01)
        self.hyper.update(hyper)
        self.max_grad_norm = 50.0
        # The loss clips rewards to [-max(1, collision_penalty, shield_penalty), 1]
        # (docs/semantics.md, docs/training.md).
        self.reward_min = -max(1.0, config.collision_penalty, shield_penalty)
        self.model = _module(params, self.h_in, self.w_in, hidden, channels)
        self.worlds = []
        for u in range(units):
            c = copy.copy(config)
            c.seed = worker_world_seed(seed, index, u)
            world = deepig.World(c)
            world.reset()  # the worker's constructor resets every unit once
            self.worlds.append(world)
        self.rng = Rng(worker_action_seed(seed, index))
        self.h = torch.zeros(self.batch, hidden)
        self.c = torch.zeros(self.batch, hidden)
        self.first_in_episode = True
        self.prev_end_state = (self.h, self.c)  # the state an episode ended with
        self.last_reward = np.zeros(self.batch)

    def _obs(self) -> torch.Tensor:
        return torch.from_numpy(np.concatenate([w.observations() for w in self.worlds]))

    def rollout(self) -> dict:
        """Steps the worlds like GradientWorker::Rollout; returns the record of it."""
        rec = dict(
            h0=self.h,
            c0=self.c,
            first_in_episode=self.first_in_episode,
            prev_end_state=self.prev_end_state,
            prev_reward=self.last_reward.copy(),
            obs=[],
            actions=[],
            rewards=[],
            probs=[],
            executed=[],
            world_rewards=[],
            safe=[],
            safe_sampled=[],
        )
        h, c = self.h, self.c
        with torch.no_grad():
            done = False
            for _ in range(self.tmax):
                obs = self._obs()
                _, logits, (h, c) = self.model(obs, (h, c))
                lp = F.log_softmax(logits, -1).numpy()
                actions = np.array(
                    [sample_inverse_cdf(lp[b], self.rng.uniform()) for b in range(self.batch)]
                )
                executed = actions.copy()
                safe, sampled = [], []
                for u, world in enumerate(self.worlds):
                    part = slice(u * self.n, (u + 1) * self.n)
                    if self.shield:
                        executed[part] = shield_sampled(
                            world, lp[part], actions[part], self.rng, self.shield_rule
                        )
                    moves = executed[part] if self.avoidance_rule == "moves" else None
                    safe.append(safe_moves(world, moves))
                    # The same rule on the sampled moves (a worker that ignored the shield).
                    sampled.append(safe_moves(world, actions[part] if moves is not None else None))
                    world.step(executed[part])
                rec["safe"].append(np.concatenate(safe))
                rec["safe_sampled"].append(np.concatenate(sampled))
                rec["executed"].append(executed)
                rewards = np.concatenate([w.rewards for w in self.worlds]).astype(np.float64)
                rec["world_rewards"].append(rewards.copy())
                if self.shield_penalty > 0:  # a replaced move pays for its would-be collision
                    gave_way = executed != actions
                    rewards[gave_way] = np.minimum(rewards[gave_way], -self.shield_penalty)
                rec["obs"].append(obs)
                rec["actions"].append(actions)
                rec["rewards"].append(rewards)
                rec["probs"].append(np.exp(lp.astype(np.float64)))
                if self.worlds[0].truncated:
                    done = True
                    break
        rec["done"] = done
        rec["obs_after"] = self._obs()  # s_T (the last observation of the episode when done)
        rec["state_after"] = (h, c)
        self.last_reward = rec["rewards"][-1]
        if done:
            for world in self.worlds:
                world.reset()
            self.prev_end_state = (h, c)
            self.h = torch.zeros(self.batch, self.hidden)
            self.c = torch.zeros(self.batch, self.hidden)
            self.first_in_episode = True
        else:
            self.h, self.c = h, c
            self.first_in_episode = False
        return rec

    def gradient(self, rec: dict, variant: str = "textbook") -> tuple[np.ndarray, float]:
        """The clipped gradient and the loss of a recorded rollout, the textbook way or
        with one rule broken (``variant``)."""
        gamma, lam = self.hyper["gamma"], self.hyper["gae_lambda"]
        h, c = rec["h0"], rec["c0"]
        if variant == "lstm_reset_every_rollout":
            h, c = torch.zeros_like(h), torch.zeros_like(c)
        if variant == "lstm_kept_across_episodes" and rec["first_in_episode"]:
            h, c = rec["prev_end_state"]
        self.model.zero_grad()
        values, logps, entropies, lps = [], [], [], []
        for t, obs in enumerate(rec["obs"]):
            h_before, c_before = h, c
            v, logits, (h, c) = self.model(obs, (h, c))
            lp = F.log_softmax(logits, -1)
            lps.append(lp)
            values.append(v[:, 0])
            scored = rec["executed" if variant == "loss_on_shielded_actions" else "actions"][t]
            logps.append(lp[torch.arange(self.batch), torch.from_numpy(scored)])
            entropies.append(-(lp.exp() * lp).sum(1))
        low = -1.0 if variant == "penalty_clipped_to_one" else self.reward_min
        paid = rec["world_rewards" if variant == "shield_replacements_free" else "rewards"]
        rewards = [np.clip(r, low, 1.0) for r in paid]
        if variant == "reward_one_step_late":  # r_{t-1} credited to a_t
            first = np.zeros(self.batch)
            if not rec["first_in_episode"]:
                first = np.clip(rec["prev_reward"], low, 1.0)
            rewards = [first] + rewards[:-1]
        bootstrap = not rec["done"]
        if variant == "no_bootstrap":
            bootstrap = False
        if variant == "bootstrap_at_truncation":
            bootstrap = True
        if variant == "bootstrap_with_stale_lstm_state":
            h, c = h_before, c_before
        R = torch.zeros(self.batch)
        if bootstrap:
            with torch.no_grad():
                v, _, _ = self.model(rec["obs_after"], (h.detach(), c.detach()))
            R = v[:, 0]
        values.append(R)
        policy_loss = value_loss = 0
        gae = torch.zeros(self.batch)
        for i in reversed(range(len(rewards))):
            r = torch.from_numpy(rewards[i]).float()
            R = gamma * R + r
            advantage = R - values[i]
            value_loss = value_loss + 0.5 * advantage.pow(2)
            delta = r + gamma * values[i + 1].detach() - values[i].detach()
            gae = gae * gamma * lam + delta
            policy_loss = policy_loss - logps[i] * gae - self.hyper["entropy_coef"] * entropies[i]
        loss = (policy_loss + self.hyper["value_coef"] * value_loss).sum()
        if self.avoidance_coef > 0 and variant != "avoidance_ignored":
            # coef * -log P(safe move) where a robot has safe and unsafe moves.
            key = "safe_sampled" if variant == "avoidance_on_sampled_moves" else "safe"
            for t, lp in enumerate(lps):
                safe = torch.from_numpy(rec[key][t])
                some = safe.any(1) & ~safe.all(1)
                log_safe = torch.logsumexp(lp.masked_fill(~safe, float("-inf")), 1)
                loss = loss - self.avoidance_coef * log_safe[some].sum()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.model.parameters(), self.max_grad_norm)
        grad = torch.cat([p.grad.reshape(-1) for p in self.model.parameters()]).numpy().copy()
        return grad, float(loss.detach())


BROKEN = (
    "no_bootstrap",
    "bootstrap_at_truncation",
    "bootstrap_with_stale_lstm_state",
    "lstm_reset_every_rollout",
    "lstm_kept_across_episodes",
    "reward_one_step_late",
)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-12))


@pytest.mark.parametrize(
    "nt,tmax", [(7, 3), (6, 3)], ids=["episode-ends-mid-rollout", "episode-ends-at-rollout-end"]
)
def test_worker_rollouts_equal_the_textbook_a3c_loop(nt, tmax):
    """Rollouts over three episodes (2 units x 2 robots, collisions possible): the worker's
    gradient and loss equal the replay's; each broken rule gives another gradient."""
    torch.set_num_threads(1)
    h = w = 6
    config = deepig.make_config(rows=3, cols=3, nt=nt, num_robots=2, obs_height=h, obs_width=w)
    seed, index, units, gamma = 5, 1, 2, 0.9
    params = _lively_params(3, h, w)
    worker = _core.GradientWorker(
        config, index=index, seed=seed, units_per_thread=units, tmax=tmax, gamma=gamma
    )
    worker.set_params(params)
    replay = Replay(config, seed, index, units, tmax, params, gamma=gamma)
    rollouts_per_episode = -(-nt // tmax)
    worst = {v: 0.0 for v in BROKEN}
    episodes_seen, collisions = 0, 0
    for k in range(3 * rollouts_per_episode):
        grad, agent_steps, episodes, loss = worker.rollout()
        rec = replay.rollout()
        steps = len(rec["obs"])
        expected_steps = (
            tmax if (k + 1) % rollouts_per_episode else nt - tmax * (rollouts_per_episode - 1)
        )
        assert steps == expected_steps and agent_steps == steps * replay.batch, k
        assert episodes == (units if rec["done"] else 0), k
        ours, our_loss = replay.gradient(rec)
        assert _rel(ours, grad) < 2e-4, (k, _rel(ours, grad))
        assert our_loss == pytest.approx(loss, rel=1e-4, abs=1e-5), k
        for variant in BROKEN:
            worst[variant] = max(worst[variant], _rel(replay.gradient(rec, variant)[0], grad))
        episodes_seen += episodes
        collisions += sum(int((r == -1).sum()) for r in rec["rewards"])
    assert episodes_seen == 3 * units
    assert collisions > 0  # the -1 collision rewards were exercised too
    # Every broken rule moves the gradient by far more than the agreement tolerance (the
    # smallest such move seen was 0.08).
    for variant, err in worst.items():
        assert err > 1e-2, (variant, err)


def _agreeing_rollouts(config, rollouts: int, **options):
    """A worker and its replay (3 x 3 grid worlds, 2 units, tmax 3, lively parameters):
    for each of ``rollouts`` rollouts, checks that the worker's gradient and loss equal
    the replay's and yields ``(k, record, worker gradient, replay)``."""
    torch.set_num_threads(1)
    seed, index, units, tmax = 5, 0, 2, 3
    params = _lively_params(
        3,
        config.obs_height,
        config.obs_width,
        options.get("hidden", 256),
        options.get("channels", 32),
    )
    worker = _core.GradientWorker(
        config, index=index, seed=seed, units_per_thread=units, tmax=tmax, **options
    )
    worker.set_params(params)
    replay = Replay(config, seed, index, units, tmax, params, **options)
    for k in range(rollouts):
        grad, _, _, loss = worker.rollout()
        rec = replay.rollout()
        ours, our_loss = replay.gradient(rec)
        assert _rel(ours, grad) < 2e-4, (k, _rel(ours, grad))
        assert our_loss == pytest.approx(loss, rel=1e-4, abs=1e-5), k
        yield k, rec, grad, replay


@pytest.mark.parametrize("hidden", [24, 300])
def test_worker_gradient_with_another_lstm_size(hidden):
    """hidden=H: the worker's network has an LSTM of H units, and its gradient and loss
    equal the torch replay's of that size over rollouts that cross an episode's end."""
    config = deepig.make_config(rows=3, cols=3, nt=5, num_robots=2, obs_height=6, obs_width=6)
    grads = [grad for _, _, grad, _ in _agreeing_rollouts(config, 4, hidden=hidden)]
    specs = dict(deepig.nn_param_specs(6, 6, hidden))
    assert specs["lstm.weight_hh"] == (4 * hidden, hidden)
    assert grads[0].size == sum(int(np.prod(s)) for s in specs.values())


@pytest.mark.parametrize("channels", [16, 64])
def test_worker_gradient_with_another_filter_count(channels):
    """channels=F: the worker's convolutions have F filters (the GEMM kernels, which the
    32-filter network's register tiles do not cover), and its gradient and loss equal the
    torch replay's of that size over rollouts that cross an episode's end."""
    config = deepig.make_config(rows=3, cols=3, nt=5, num_robots=2, obs_height=6, obs_width=6)
    grads = [grad for _, _, grad, _ in _agreeing_rollouts(config, 4, channels=channels)]
    specs = dict(deepig.nn_param_specs(6, 6, 256, channels))
    assert specs["conv2.weight"] == (channels, channels, 3, 3)
    assert grads[0].size == sum(int(np.prod(s)) for s in specs.values())


def test_worker_pays_the_whole_collision_penalty():
    """With collision_penalty = 3 the worker's gradient equals the replay's with rewards
    clipped to [-3, 1], and not the one with the classic [-1, 1] clip."""
    config = deepig.make_config(
        rows=3, cols=3, nt=6, num_robots=3, obs_height=6, obs_width=6, collision_penalty=3.0
    )
    collisions, worst = 0, 0.0
    for _, rec, grad, replay in _agreeing_rollouts(config, 8):
        hits = sum(int((r == -3.0).sum()) for r in rec["rewards"])
        if hits:
            worst = max(worst, _rel(replay.gradient(rec, "penalty_clipped_to_one")[0], grad))
        collisions += hits
    assert collisions > 0
    assert worst > 1e-2, worst


def _replaced(rec: dict) -> int:
    """Robot-steps of a recorded rollout whose sampled action the shield replaced."""
    return sum(int((a != e).sum()) for a, e in zip(rec["actions"], rec["executed"]))


def test_shielded_worker_scores_the_sampled_actions():
    """With shield=True the worker steps its worlds with the shielded actions (replacements
    drawn from its action stream) and scores the sampled ones: its gradient equals the
    replay's, not the one of a loss on the shielded actions, and nobody collides."""
    config = deepig.make_config(rows=3, cols=3, nt=6, num_robots=3, obs_height=6, obs_width=6)
    replaced, worst = 0, 0.0
    for k, rec, grad, replay in _agreeing_rollouts(config, 8, shield=True):
        assert all((r > -1).all() for r in rec["rewards"]), k  # no collision
        moved = _replaced(rec)
        if moved:
            worst = max(worst, _rel(replay.gradient(rec, "loss_on_shielded_actions")[0], grad))
        replaced += moved
    assert replaced > 0
    assert worst > 1e-2, worst


def test_shielded_worker_follows_the_positions_rule():
    """With shield_rule="positions" the worker's worlds give way to every cell a
    lower-indexed robot can reach: its gradients equal a replay's with that rule over
    eight rollouts, and it replaces more moves than the intent rule. (On this 3 x 3 grid
    a robot is sometimes left with no clear move; it then keeps its own and may collide.)"""
    config = deepig.make_config(rows=3, cols=3, nt=6, num_robots=3, obs_height=6, obs_width=6)
    replaced = {}
    for rule in ("intent", "positions"):
        replaced[rule] = 0
        for _, rec, _, _ in _agreeing_rollouts(config, 8, shield=True, shield_rule=rule):
            replaced[rule] += _replaced(rec)
    assert replaced["positions"] > replaced["intent"] > 0, replaced


def test_shield_penalty_pays_the_robots_that_gave_way():
    """With shield=True and shield_penalty = 2 a robot whose sampled move the shield
    replaced is paid -2 for that step: the worker's gradient equals the replay's with
    those rewards (clipped to [-2, 1]), and not the one with the worlds' own rewards."""
    config = deepig.make_config(rows=3, cols=3, nt=6, num_robots=3, obs_height=6, obs_width=6)
    replaced, worst = 0, 0.0
    for k, rec, grad, replay in _agreeing_rollouts(config, 8, shield=True, shield_penalty=2.0):
        moved = _replaced(rec)
        paid = sum(int((r == -2.0).sum()) for r in rec["rewards"])
        assert paid == moved, k  # nobody collides, so exactly the replaced ones pay
        if moved:
            worst = max(worst, _rel(replay.gradient(rec, "shield_replacements_free")[0], grad))
        replaced += moved
    assert replaced > 0
    assert worst > 1e-2, worst


@pytest.mark.parametrize("rule,shield", [("reachable", False), ("moves", False), ("moves", True)])
def test_avoidance_term_teaches_the_safe_moves(rule, shield):
    """With avoidance_coef = 0.5 the worker's gradient and loss equal a torch replay's
    whose loss adds 0.5 * -log P(safe move) (the safe moves of ``rule`` computed here, in
    NumPy), over eight rollouts of three robots on a 3 x 3 grid, and not the replay's
    without the term. Without the shield the worlds step the sampled moves; with it the
    moves rule counts the moves the shield let through, not the sampled ones."""
    config = deepig.make_config(rows=3, cols=3, nt=6, num_robots=3, obs_height=6, obs_width=6)
    mixed, worst, worst_sampled = 0, 0.0, 0.0
    for _, rec, grad, replay in _agreeing_rollouts(
        config, 8, avoidance_coef=0.5, avoidance_rule=rule, shield=shield
    ):
        if not shield:
            assert all((a == e).all() for a, e in zip(rec["actions"], rec["executed"]))
        some = sum(int((s.any(1) & ~s.all(1)).sum()) for s in rec["safe"])
        if some:
            worst = max(worst, _rel(replay.gradient(rec, "avoidance_ignored")[0], grad))
        if any((a != b).any() for a, b in zip(rec["safe"], rec["safe_sampled"])):
            wrong = replay.gradient(rec, "avoidance_on_sampled_moves")[0]
            worst_sampled = max(worst_sampled, _rel(wrong, grad))
        mixed += some
    assert mixed > 0
    assert worst > 1e-2, worst
    if shield:  # the shield replaced moves that changed which cells were safe
        assert worst_sampled > 1e-2, worst_sampled


def test_avoidance_coef_is_checked_by_the_worker():
    """avoidance_coef outside [0, 100], NaN or of the wrong type, and an unknown
    avoidance_rule, are refused by name."""
    config = deepig.make_config(rows=3, cols=3, nt=6, num_robots=2, obs_height=6, obs_width=6)
    for bad in (-0.1, float("nan"), 101.0, float("inf")):
        with pytest.raises(ValueError, match="avoidance_coef"):
            _core.GradientWorker(config, index=0, seed=1, avoidance_coef=bad)
    with pytest.raises(ValueError, match="avoidance_rule"):
        _core.GradientWorker(config, index=0, seed=1, avoidance_rule="nearest")
    with pytest.raises(ValueError, match="avoidance_rule must be one of reachable, moves"):
        deepig.Trainer(robots=2, agent_steps=1000, avoidance_rule="all")
    with pytest.raises((TypeError, ValueError), match="avoidance_coef"):
        deepig.Trainer(robots=2, agent_steps=1000, avoidance_coef="much")


def test_shield_penalty_needs_the_shield():
    """shield_penalty without shield=True, or outside [0, 100], is refused by name."""
    config = deepig.make_config(rows=3, cols=3, nt=6, num_robots=2, obs_height=6, obs_width=6)
    for options in (
        {"shield_penalty": 1.0},
        {"shield": True, "shield_penalty": -1.0},
        {"shield": True, "shield_penalty": float("nan")},
        {"shield": True, "shield_penalty": 101.0},
    ):
        with pytest.raises(ValueError, match="shield_penalty"):
            _core.GradientWorker(config, index=0, seed=1, **options)


def test_shield_rule_is_checked_by_the_worker():
    """shield_rule other than intent without shield=True, an unknown rule, or one of the
    wrong type, is refused by name; the positions rule with the shield is accepted."""
    config = deepig.make_config(rows=3, cols=3, nt=6, num_robots=2, obs_height=6, obs_width=6)
    for options, kind, message in (
        ({"shield_rule": "positions"}, ValueError, "shield_rule.*needs shield=True"),
        ({"shield": True, "shield_rule": "nearest"}, ValueError, "shield_rule.*one of intent"),
        ({"shield": True, "shield_rule": 3}, (TypeError, ValueError), "shield_rule"),
    ):
        with pytest.raises(kind, match=message):
            _core.GradientWorker(config, index=0, seed=1, **options)
    _core.GradientWorker(config, index=0, seed=1, shield=True, shield_rule="positions")


def test_worker_action_frequencies_follow_the_softmax():
    """The worker's own samples, read off its gradient: on a 1 x 1 grid every reward is 0;
    with gamma = 0, a constant value 1 and no entropy bonus, gae = -1 and the gradient of
    actor_linear.bias is count_j - T p_j. Pearson's chi-square (3 dof) against p."""
    h = w = 1
    config = deepig.make_config(rows=1, cols=1, nt=10_000, num_robots=1, obs_height=h, obs_width=w)
    sl = _named_slices(h, w)
    params = np.zeros(sl["actor_linear.bias"].stop, np.float32)
    logits = np.log(np.array([0.1, 0.2, 0.3, 0.4]))
    params[sl["actor_linear.bias"]] = logits
    params[sl["critic_linear.bias"]] = 1.0
    units, tmax = 100, 50
    worker = _core.GradientWorker(
        config,
        index=0,
        seed=11,
        units_per_thread=units,
        tmax=tmax,
        gamma=0.0,
        entropy_coef=0.0,
        max_grad_norm=1e12,
    )
    worker.set_params(params)
    lp = torch.log_softmax(torch.from_numpy(logits.astype(np.float32)), 0).numpy()
    p = np.exp(lp.astype(np.float64))
    counts = np.zeros(4)
    rollouts = 4
    for _ in range(rollouts):
        grad, agent_steps, _, _ = worker.rollout()
        raw = grad[sl["actor_linear.bias"]].astype(np.float64) + agent_steps * p
        np.testing.assert_allclose(raw, np.round(raw), atol=0.05)  # they are counts
        assert np.round(raw).sum() == agent_steps
        counts += np.round(raw)
    n = rollouts * units * tmax
    chi2 = float(((counts - n * p) ** 2 / (n * p)).sum())
    assert chi2 < 21.1, (counts, n * p, chi2)  # p = 1e-4 for 3 dof
    # The statistic would catch a sampler that ignored the probabilities.
    uniform = np.full(4, 0.25)
    assert float(((counts - n * uniform) ** 2 / (n * uniform)).sum()) > 100


def test_policy_sampling_frequencies_follow_the_softmax():
    """Policy.act(greedy=False) (the evaluator's sampler) against its own probabilities, on
    one batch of 40000 copies of an observation; greedy is the argmax."""
    h = w = 6
    params = _lively_params(4, h, w)
    policy = deepig.Policy(params, h, w, seed=3)
    world = deepig.World(deepig.make_config(rows=3, cols=3, obs_height=h, obs_width=w))
    world.reset(seed=1)
    obs = np.repeat(world.observations(), 40_000, axis=0)
    state = policy.initial_state(40_000)
    out = policy.evaluate_outputs(obs[:1], (state[0][:1], state[1][:1]))
    p = np.exp(out["log_probs"][0].astype(np.float64))
    assert p.min() > 0.03 and p.max() < 0.8, p  # a test of four genuinely different odds
    actions, _ = policy.act(obs, state, greedy=False)
    counts = np.bincount(actions, minlength=4)
    n = len(actions)
    chi2 = float(((counts - n * p) ** 2 / (n * p)).sum())
    assert chi2 < 21.1, (counts, n * p, chi2)
    assert float(((counts - n * p[::-1]) ** 2 / (n * p[::-1])).sum()) > 100
    greedy, _ = policy.act(obs[:5], (state[0][:5], state[1][:5]), greedy=True)
    assert (greedy == np.argmax(p)).all()


# --------------------------------------------------------------------------------------
# The trainer is a GradientWorker plus Adam.


def _adam(params, grads, m, v, t, lr=1e-4, b1=0.9, b2=0.999, eps=1e-8):
    """torch.optim.Adam's single-tensor update in float32, in place."""
    f = np.float32
    step_size = f(lr / (1.0 - b1**t))
    bc2_sqrt = f(np.sqrt(1.0 - b2**t))
    m += f(1.0 - b1) * (grads - m)
    v[:] = f(b2) * v + f(1.0 - b2) * grads * grads
    params += (-step_size * m) / (np.sqrt(v) / bc2_sqrt + f(eps))


def test_one_thread_trainer_is_the_worker_plus_adam():
    """threads=1: the trainer's parameters after U updates equal nn_init(seed) updated U
    times with Adam on the gradients of GradientWorker(index 0)'s rollouts."""
    h = w = 6
    config = deepig.make_config(rows=3, cols=3, nt=9, num_robots=2, obs_height=h, obs_width=w)
    seed, units, tmax, lr, gamma = 3, 2, 4, 1e-3, 0.9
    options = dict(deepig.TABLE_I)
    options.update(
        lr=lr,
        gamma=gamma,
        tmax=tmax,
        threads=1,
        units_per_thread=units,
        seed=seed,
        max_agent_steps=1,
        eval_episodes=0,
        eval_interval_seconds=1e9,
    )
    trainer = _core.Trainer(config, options)
    trainer.train()
    updates = trainer.updates
    assert updates > 20
    worker = _core.GradientWorker(
        config, index=0, seed=seed, units_per_thread=units, tmax=tmax, gamma=gamma
    )
    params = deepig.nn_init(seed, h, w).copy()
    m, v = np.zeros_like(params), np.zeros_like(params)
    steps = 0
    for t in range(1, updates + 1):
        worker.set_params(params)
        grad, agent_steps, _, _ = worker.rollout()
        steps += agent_steps
        _adam(params, grad, m, v, t, lr=lr)
    assert steps == trainer.env_steps
    moved = np.abs(params - deepig.nn_init(seed, h, w)).max()
    assert moved > 1e-2
    np.testing.assert_allclose(trainer.params(), params, rtol=0, atol=1e-4 * moved)


# --------------------------------------------------------------------------------------
# 1a. A tiny task with a known optimum.

RASTER = np.array([[1.0, 0.0, 3.0], [0.0, 0.2, 4.0]])  # min-max scaled to [0, 4] by the env
H = W = 6  # 4 stride-2 convs: 6 -> 3 -> 2 -> 1 -> 1
NT, GAMMA = 5, 0.9
DR, DC = (-1, 0, 1, 0), (0, -1, 0, 1)
SHARP = 0.996  # see test_dynamic_programming_optimum_equals_brute_force_on_the_env


def _task(**kw):
    rows, cols = RASTER.shape
    return deepig.make_config(
        rows=rows,
        cols=cols,
        nt=NT,
        num_robots=1,
        generator="dataset",
        dataset=[RASTER],
        dataset_block=1,
        obs_height=H,
        obs_width=W,
        **kw,
    )


def _field() -> np.ndarray:
    world = deepig.World(_task())
    fields = []
    for s in range(5):
        world.reset(seed=s)
        fields.append(world.field)
    for f in fields[1:]:
        np.testing.assert_array_equal(f, fields[0])  # one field for every episode
    return fields[0]


def dp_optimum(field: np.ndarray, phi: float, nt: int, gamma: float, auc: bool = False):
    """Optimal discounted return from every start cell (or, with ``auc``, the smallest
    AUC = sum of e_1..e_nt), by dynamic programming over (cell, measured set, t), with the
    NRMSE of the measured-means estimate (unmeasured cells at phi)."""
    rows, cols = field.shape
    n = rows * cols
    weight = ((field - phi) ** 2).ravel()
    total = weight.sum()

    @cache
    def nrmse(mask: int) -> float:
        return float(np.sqrt(sum(weight[i] for i in range(n) if not mask >> i & 1) / total))

    @cache
    def value(pos: int, mask: int, t: int) -> float:
        if t == nt:
            return 0.0
        r, c = divmod(pos, cols)
        best = np.inf if auc else -np.inf
        for a in range(4):
            nr, nc = r + DR[a], c + DC[a]
            if not (0 <= nr < rows and 0 <= nc < cols):
                nr, nc = r, c
            q = nr * cols + nc
            m2 = mask | 1 << q
            if auc:
                best = min(best, nrmse(m2) + value(q, m2, t + 1))
            else:
                reward = min(max(nrmse(mask) - nrmse(m2), 0.0), 1.0)
                best = max(best, reward + gamma * value(q, m2, t + 1))
        return best

    return np.array([value(p, 1 << p, 0) for p in range(n)])


def _returns(actor, field: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Discounted return and AUC from every start cell; ``actor(world, state)``."""
    world = deepig.World(_task())
    rows, cols = field.shape
    g_out, auc_out = [], []
    for r, c in itertools.product(range(rows), range(cols)):
        world.reset_to(field, [[r, c]])
        state, g, disc = None, 0.0, 1.0
        while not world.truncated:
            action, state = actor(world, state)
            world.step([action])
            g += disc * float(world.rewards[0])
            disc *= GAMMA
        g_out.append(g)
        auc_out.append(world.auc)
    return np.array(g_out), np.array(auc_out)


def _policy_actor(policy):
    def act(world, state):
        state = state if state is not None else policy.initial_state(1)
        a, state = policy.act(world.observations(), state, greedy=True)
        return int(a[0]), state

    return act


def test_dynamic_programming_optimum_equals_brute_force_on_the_env():
    """Every one of the 4^nt action sequences from every start, stepped in deepig.World:
    the best return equals dp_optimum's, and so does the best AUC's sequence's."""
    field = _field()
    assert field.min() == 0.0 and field.max() == pytest.approx(4.0)  # [0, amplitude]
    opt = dp_optimum(field, _task().phi, NT, GAMMA)
    world = deepig.World(_task())
    rows, cols = field.shape
    best_g, second_g, min_auc, g_of_best_auc = [], [], [], []
    for r, c in itertools.product(range(rows), range(cols)):
        gs, aucs = [], []
        for seq in itertools.product(range(4), repeat=NT):
            world.reset_to(field, [[r, c]])
            g = 0.0
            for t, a in enumerate(seq):
                world.step([a])
                g += GAMMA**t * float(world.rewards[0])
            gs.append(g)
            aucs.append(world.auc)
        distinct = np.unique(np.round(gs, 9))
        best_g.append(distinct[-1])
        second_g.append(distinct[-2])
        min_auc.append(min(aucs))
        g_of_best_auc.append(gs[int(np.argmin(aucs))])
    np.testing.assert_allclose(best_g, opt, rtol=0, atol=1e-6)
    np.testing.assert_allclose(
        min_auc, dp_optimum(field, _task().phi, NT, GAMMA, auc=True), atol=1e-6
    )
    # On this field the AUC-optimal sequences are also return-optimal.
    np.testing.assert_allclose(g_of_best_auc, opt, rtol=0, atol=1e-6)
    # A policy that is suboptimal from even one start cell scores below SHARP * optimum,
    # so reaching SHARP means being optimal from every start.
    for i in range(len(opt)):
        assert (opt.sum() - opt[i] + second_g[i]) / opt.sum() < SHARP, i


@pytest.mark.parametrize(
    "tmax,threads,units",
    [(20, 1, 4), (2, 2, 2)],
    ids=["whole-episode-rollouts-1-thread", "bootstrapped-rollouts-2-threads"],
)
def test_training_reaches_the_optimal_return(tmax, threads, units):
    """Table I but lr 1e-3, gamma 0.9 and entropy_coef 0.05 (with 0.01, 2 of 5 seeds sat
    at 0.96 of the optimum for 300k agent-steps: early entropy collapse, the replay
    tests above show the loop itself is the textbook one). The greedy policy is scored
    after every ~20k agent-steps from every start cell (= the expectation over the
    uniform random starts) until it is optimal, for at most 300k agent-steps."""
    field = _field()
    opt = dp_optimum(field, _task().phi, NT, GAMMA)
    min_auc = dp_optimum(field, _task().phi, NT, GAMMA, auc=True)
    untrained, _ = _returns(_policy_actor(deepig.Policy(deepig.nn_init(0, H, W), H, W)), field)
    assert untrained.mean() < 0.5 * opt.mean()
    options = dict(deepig.TABLE_I)
    options.update(
        lr=1e-3,
        gamma=GAMMA,
        entropy_coef=0.05,
        tmax=tmax,
        threads=threads,
        units_per_thread=units,
        seed=0,
        max_agent_steps=20_000,
        eval_episodes=0,
        eval_interval_seconds=1e9,
    )
    trainer = _core.Trainer(_task(), options)
    history = []
    for _ in range(15):
        trainer.train()
        g, auc = _returns(_policy_actor(deepig.Policy(trainer.params(), H, W)), field)
        history.append(
            (
                trainer.env_steps,
                round(g.mean() / opt.mean(), 4),
                round(auc.mean() / min_auc.mean(), 4),
            )
        )
        if g.mean() >= SHARP * opt.mean():
            break
    # Optimal from every start cell (see SHARP), and so is the AUC.
    assert g.mean() >= SHARP * opt.mean(), history
    np.testing.assert_allclose(g, opt, rtol=0, atol=1e-6)
    np.testing.assert_allclose(auc, min_auc, rtol=0, atol=1e-6)
