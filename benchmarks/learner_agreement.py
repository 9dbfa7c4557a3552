"""Does the C++ MR-A3C learn like the PyTorch reference A3C, for the same agent-steps?

Both learners run the same algorithm with one worker and one environment (the C++
trainer with ``threads=1, units=1``; the reference loop of
``benchmarks/torch_a3c_reference.py`` in one process): the paper's network, Table I's
loss and clipping, Adam, ``tmax``-step rollouts, the same ``lr`` / ``gamma``. Both
start from the same initial weights (``deepig.nn_init(seed)``, the ikostrikov
initialisation the C++ trainer uses; the reference script itself would start from
PyTorch's default initialisation). For every seed, both are stopped at the same
agent-step checkpoints and their greedy policies are scored on the same held-out
episodes (``deepig.Policy.evaluate``: seeds ``EVAL_SEED + i``, the trainer's own
evaluator). The C++ trainer only checks its budget every 0.2 s, so its checkpoints
overshoot a little; the table gives both learners' mean agent-steps.

Verdict: at every checkpoint after the first, the difference of the means must lie
within the seed spread: ``|diff| <= t * se`` with ``se = sqrt(sd_cpp^2 / n + sd_torch^2 /
n)`` and ``t`` the two-sided 95% quantile of Student's t with Welch's degrees of freedom
(Welch's test not rejecting at 5%; with 3 seeds per learner ``t`` is about 3-4, where
the normal ``2 se`` would flag one checkpoint in four by chance), or within
``--tolerance`` AUC (differences that small are not worth chasing with 3 seeds). The
``2 se`` bound is printed as well.

Run (about 5 minutes on two busy cores)::

    nice -n 10 python benchmarks/learner_agreement.py
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import time
from pathlib import Path
from typing import Any, Optional

import numpy as np

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import deepig  # noqa: E402
from deepig import _core  # noqa: E402

EVAL_SEED = 1_000_000_007


def _reference_module() -> Any:
    """benchmarks/torch_a3c_reference.py, imported by path (its SharedAdam is reused)."""
    path = Path(__file__).with_name("torch_a3c_reference.py")
    spec = importlib.util.spec_from_file_location("torch_a3c_reference", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def flat_to_state_dict(flat: np.ndarray, in_height: int, in_width: int) -> dict[str, Any]:
    """Flat C++ parameters as the torch module's state dict (PyTorch names and order)."""
    import torch

    out, offset = {}, 0
    for name, shape in _core.nn_param_specs(in_height, in_width):
        size = int(np.prod(shape))
        out[name] = torch.from_numpy(np.array(flat[offset : offset + size]).reshape(shape))
        offset += size
    return out


def state_dict_to_flat(module: Any) -> np.ndarray:
    """The torch module's parameters as the C++ flat vector."""
    return np.concatenate([p.detach().numpy().reshape(-1) for p in module.parameters()]).astype(
        np.float32
    )


def train_torch(
    env: dict[str, Any],
    checkpoints: list[int],
    seed: int,
    lr: float,
    gamma: float,
    tmax: int,
    gae_lambda: float = 1.0,
    entropy_coef: float = 0.01,
    value_coef: float = 0.5,
    max_grad_norm: float = 50.0,
    as_written: bool = False,
) -> list[tuple[int, np.ndarray]]:
    """The reference A3C loop (torch_a3c_reference._worker) with one worker.

    Stops at the first rollout end at or after each of ``checkpoints`` (agent-steps)
    and returns ``(agent_steps, flat params)`` there. The rollout, loss and update are
    the reference's lines, with its constants made parameters, and one fix: the local
    model's gradients are cleared before each backward. The reference as written
    (``as_written=True``) never clears them: ``optimizer.zero_grad()`` only drops the
    shared model's ``.grad`` references (``set_to_none`` is torch 2's default), the
    local model's ``.grad`` tensors live on, and every ``backward()`` adds the new
    rollout's gradient to the (clipped) sum of all earlier ones. ikostrikov's original
    relied on ``zero_grad`` zeroing the shared tensor in place, which aliased the local
    one.
    """
    import torch
    import torch.nn.functional as F
    from deepig.torch_compat import actor_critic_module

    torch.set_num_threads(1)
    torch.manual_seed(seed)
    ref = _reference_module()
    h, w = env.get("obs_height", 42), env.get("obs_width", 42)
    shared = actor_critic_module(h, w)
    shared.load_state_dict(flat_to_state_dict(deepig.nn_init(seed, h, w), h, w))
    optimizer = ref._make_shared_adam(shared.parameters(), lr)
    world = deepig.World(deepig.make_config(**env))
    world.reset(seed=1000 + seed)
    model = actor_critic_module(h, w)
    n = world.num_robots
    hx = torch.zeros(n, 256)
    cx = torch.zeros(n, 256)
    steps, out, pending = 0, [], sorted(checkpoints)
    while pending and pending[0] <= 0:
        out.append((0, state_dict_to_flat(shared)))
        pending.pop(0)
    while pending:
        model.load_state_dict(shared.state_dict())
        hx, cx = hx.detach(), cx.detach()
        values, log_probs, rewards, entropies = [], [], [], []
        done = False
        for _ in range(tmax):
            obs = torch.from_numpy(world.observations())
            value, logit, (hx, cx) = model(obs, (hx, cx))
            prob = F.softmax(logit, -1)
            log_prob = F.log_softmax(logit, -1)
            entropies.append(-(log_prob * prob).sum(1))
            action = prob.multinomial(num_samples=1).detach()
            log_probs.append(log_prob.gather(1, action)[:, 0])
            world.step(action[:, 0].numpy())
            rewards.append(torch.from_numpy(np.clip(world.rewards, -1, 1)))
            values.append(value[:, 0])
            steps += n
            if world.truncated:
                done = True
                break
        R = torch.zeros(n)
        if not done:
            value, _, _ = model(torch.from_numpy(world.observations()), (hx, cx))
            R = value[:, 0].detach()
        values.append(R)
        policy_loss = value_loss = 0
        gae = torch.zeros(n)
        for i in reversed(range(len(rewards))):
            R = gamma * R + rewards[i]
            advantage = R - values[i]
            value_loss = value_loss + 0.5 * advantage.pow(2)
            delta = rewards[i] + gamma * values[i + 1].detach() - values[i].detach()
            gae = gae * gamma * gae_lambda + delta
            policy_loss = policy_loss - log_probs[i] * gae - entropy_coef * entropies[i]
        optimizer.zero_grad()
        if not as_written:
            model.zero_grad(set_to_none=True)
        (policy_loss + value_coef * value_loss).sum().backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), max_grad_norm)
        for p, sp in zip(model.parameters(), shared.parameters()):
            sp._grad = p.grad
        optimizer.step()
        if done:
            world.reset()
            hx = torch.zeros(n, 256)
            cx = torch.zeros(n, 256)
        while pending and steps >= pending[0]:
            out.append((steps, state_dict_to_flat(shared)))
            pending.pop(0)
    return out


def train_cpp(
    env: dict[str, Any], checkpoints: list[int], seed: int, lr: float, gamma: float, tmax: int
) -> list[tuple[int, np.ndarray]]:
    """The C++ trainer (one thread, one unit), stopped at ``checkpoints`` agent-steps."""
    options: dict[str, Any] = dict(deepig.TABLE_I)
    options.update(
        lr=lr,
        gamma=gamma,
        tmax=tmax,
        threads=1,
        units_per_thread=1,
        seed=seed,
        max_agent_steps=1 << 60,
        eval_episodes=0,
        eval_interval_seconds=1e9,
    )
    trainer = _core.Trainer(deepig.make_config(**env), options)
    out = []
    for target in sorted(checkpoints):
        if target <= 0:  # train() always runs at least one 0.2 s tick
            out.append((0, trainer.params()))
            continue
        trainer.train(lambda p, target=target: p["env_steps"] < target)
        out.append((int(trainer.env_steps), trainer.params()))
    return out


def evaluate(params: np.ndarray, env: dict[str, Any], episodes: int) -> float:
    """Greedy mean AUC on the held-out seeds EVAL_SEED + i."""
    policy = deepig.Policy(params, env.get("obs_height", 42), env.get("obs_width", 42))
    return float(policy.evaluate(episodes=episodes, seed=EVAL_SEED, greedy=True, **env)["mean_auc"])


def welch(diff: float, sd_a: float, sd_b: float, n: int) -> tuple[float, float]:
    """(two-sided 95% t quantile, p-value) of Welch's test, n samples per group."""
    va, vb = sd_a**2 / n, sd_b**2 / n
    if n < 2 or va + vb == 0:
        return 2.0, 1.0 if diff == 0 else 0.0
    df = (va + vb) ** 2 / (va**2 / (n - 1) + vb**2 / (n - 1))
    try:
        from scipy import stats
    except ImportError:  # pragma: no cover - scipy comes with scikit-learn (test extra)
        return 2.0, float("nan")
    t = abs(diff) / np.sqrt(va + vb)
    return float(stats.t.ppf(0.975, df)), float(2 * stats.t.sf(t, df))


def main(argv: Optional[list[str]] = None) -> int:
    """Trains, evaluates, prints the table and the verdict; exit status 1 on disagreement."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--checkpoints", type=int, nargs="+", default=[0, 6_000, 12_000, 24_000])
    ap.add_argument("--lr", type=float, default=1e-3)
    ap.add_argument("--gamma", type=float, default=0.7)
    ap.add_argument("--tmax", type=int, default=20)
    ap.add_argument("--episodes", type=int, default=100, help="held-out evaluation episodes")
    ap.add_argument("--tolerance", type=float, default=0.5, help="AUC always counted as agreement")
    ap.add_argument("--rows", type=int, default=4)
    ap.add_argument("--nt", type=int, default=16)
    ap.add_argument("--generator", default="boxes")
    ap.add_argument("--obs", type=int, default=8, help="observation height = width")
    ap.add_argument(
        "--reference-as-written",
        action="store_true",
        help="train torch exactly as torch_a3c_reference.py does (gradients accumulate)",
    )
    args = ap.parse_args(argv)
    env = dict(
        rows=args.rows,
        cols=args.rows,
        nt=args.nt,
        generator=args.generator,
        num_robots=1,
        obs_height=args.obs,
        obs_width=args.obs,
    )
    load = os.getloadavg()[0]
    print(
        f"task {env}, lr {args.lr:g}, gamma {args.gamma:g}, tmax {args.tmax}, seeds {args.seeds}, "
        f"{args.episodes} held-out episodes; torch "
        f"{'as written (gradients accumulate)' if args.reference_as_written else 'fixed'}; "
        f"load average {load:.2f}",
        flush=True,
    )
    for name in ("meander", "random"):
        seeds = range(EVAL_SEED, EVAL_SEED + args.episodes)
        r = deepig.planners.make(name, seed=0).evaluate(seeds, num_threads=1, **env)
        print(f"  {name}: AUC {float(np.mean(r['auc'])):.2f}", flush=True)
    aucs: dict[str, np.ndarray] = {}
    steps: dict[str, np.ndarray] = {}

    def torch_fn(*a: Any) -> list[tuple[int, np.ndarray]]:
        return train_torch(*a, as_written=args.reference_as_written)

    for learner, fn in (("C++", train_cpp), ("torch", torch_fn)):
        a = np.zeros((len(args.seeds), len(args.checkpoints)))
        s = np.zeros_like(a)
        for i, seed in enumerate(args.seeds):
            t0 = time.monotonic()
            ckpts = fn(env, args.checkpoints, seed, args.lr, args.gamma, args.tmax)
            for j, (n, params) in enumerate(ckpts):
                s[i, j] = n
                a[i, j] = evaluate(params, env, args.episodes)
            print(
                f"  {learner} seed {seed}: {time.monotonic() - t0:.1f} s, AUC "
                + " ".join(f"{x:.2f}" for x in a[i]),
                flush=True,
            )
        aucs[learner], steps[learner] = a, s
    n = len(args.seeds)
    print(
        f"\n{'agent-steps (C++ / torch)':>26} | {'C++ AUC':>14} | {'torch AUC':>14} | "
        f"{'diff':>6} | {'2 se':>5} | {'t se':>5} | {'Welch p':>7} | agree"
    )
    agree_all = True
    for j in range(len(args.checkpoints)):
        c, t = aucs["C++"][:, j], aucs["torch"][:, j]
        sd_c, sd_t = (c.std(ddof=1), t.std(ddof=1)) if n > 1 else (0.0, 0.0)
        se = float(np.sqrt(sd_c**2 / n + sd_t**2 / n))
        diff = c.mean() - t.mean()
        t_bound, p_value = welch(diff, sd_c, sd_t, n)
        ok = abs(diff) <= max(t_bound * se, args.tolerance)
        if j > 0:
            agree_all &= bool(ok)
        label = f"{steps['C++'][:, j].mean():,.0f} / {steps['torch'][:, j].mean():,.0f}"
        print(
            f"{label:>26} | {c.mean():6.2f} ± {sd_c:5.2f} | {t.mean():6.2f} ± {sd_t:5.2f} | "
            f"{diff:+6.2f} | {2 * se:5.2f} | {t_bound * se:5.2f} | {p_value:7.3f} | "
            f"{'yes' if ok else 'NO'}"
        )
    print(
        "\nverdict: "
        + (
            "the C++ trainer and the PyTorch reference agree within the seed spread"
            if agree_all
            else "the learners DISAGREE beyond the seed spread at some checkpoint"
        )
    )
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    return 0 if agree_all else 1


if __name__ == "__main__":
    sys.exit(main())
