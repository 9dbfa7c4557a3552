"""Do the learner's reward and the AUC rank two policies alike? Returns against AUC.

    python tools/greedy_returns.py runs/a/checkpoint.ckpt runs/b/checkpoint.ckpt \
        --episodes 1000 [--sampled] [--gamma 0.95] [--out docs/results/x.json]

Each policy runs the same fresh boxes episodes (seeds from ``--seed``, as
``tools/compare_agents.py``) and is paid the first policy's training reward
(information gain, coverage bonus, collision penalty; docs/semantics.md), so all are
scored by one reward.
Per policy: the AUC, the reward per step, the information-gain part of it (the reward
less the coverage bonus of each newly measured cell) and the discounted return
``G_t = sum_k gamma^k r_{t+k}`` averaged over every step of every episode: that mean
is what an actor-critic learner raises (gamma: ``--gamma``, else the first policy's
trainer gamma). The policies act greedily unless ``--sampled`` (then with each policy's
own random stream, not one seeded per episode as ``deepig.evaluate``'s). Prints the paired
differences of the later policies to the first: if one earns more return and scores a
worse AUC, the reward and the AUC disagree between them.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Optional

import numpy as np
from compare_agents import load, paired, save_summary
from deepig import _core

#: The first seed of the episodes, as tools/compare_agents.py's.
FRESH_SEED = 7_000_000_000


#: The config fields that make the reward.
REWARD_FIELDS = ("coverage_bonus", "reward_mode", "collision_penalty", "auc_weighted_reward")


def discounted_returns(rewards: np.ndarray, gamma: float) -> np.ndarray:
    """``G_t = sum_k gamma^k r_{t+k}`` for every step of one episode."""
    returns = np.empty(len(rewards))
    acc = 0.0
    for t in range(len(rewards) - 1, -1, -1):
        acc = rewards[t] + gamma * acc
        returns[t] = acc
    return returns


def rollouts(
    agent: str, episodes: int, seed: int, gamma: float, greedy: bool, reward: dict
) -> dict[str, np.ndarray]:
    """Per episode: AUC, reward per step, its information part, mean discounted return."""
    if reward.get("auc_weighted_reward"):
        raise ValueError("auc_weighted_reward: the information part assumes unweighted rewards")
    policy = load(agent)
    config = policy.env_config("boxes", num_robots=1, **reward)
    world = _core.World(config)
    nt, bonus = config.nt, config.coverage_bonus
    out = {k: np.empty(episodes) for k in ("auc", "reward", "info_reward", "mean_return")}
    for i in range(episodes):
        world.reset(seed + i)
        state = policy.initial_state(1)
        rewards, new_cells = np.empty(nt), np.empty(nt)
        measured = int((np.asarray(world.counts) > 0).sum())
        for t in range(nt):
            actions, state = policy.act(world.observations(), state, greedy=greedy)
            world.step(np.asarray(actions, dtype=np.int32))
            rewards[t] = float(world.rewards[0])
            now = int((np.asarray(world.counts) > 0).sum())
            new_cells[t], measured = now - measured, now
        returns = discounted_returns(rewards, gamma)
        out["auc"][i] = world.auc
        out["reward"][i] = rewards.mean()
        out["info_reward"][i] = (rewards - bonus * new_cells * (rewards > -1)).mean()
        out["mean_return"][i] = returns.mean()
    return out


def main(argv: Optional[list[str]] = None) -> None:
    """Command line: see the module doc."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("agents", nargs="+", help="checkpoints or pretrained:NAME")
    ap.add_argument("--episodes", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=FRESH_SEED)
    ap.add_argument("--gamma", type=float, default=None)
    ap.add_argument("--sampled", action="store_true", help="sample actions (default greedy)")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    first = load(args.agents[0])
    gamma = args.gamma
    if gamma is None:
        gamma = float(first.metadata.get("trainer", {}).get("gamma", 0.95))
    env = first.metadata.get("env", {})
    reward = {k: env[k] for k in REWARD_FIELDS if k in env}
    results = {
        a: rollouts(a, args.episodes, args.seed, gamma, not args.sampled, reward)
        for a in args.agents
    }
    base = results[args.agents[0]]
    summary = {
        "episodes": args.episodes,
        "seed": args.seed,
        "gamma": gamma,
        "greedy": not args.sampled,
        "reward": reward,
        "agents": {},
    }
    for agent, r in results.items():
        row = {}
        for key, values in r.items():
            row[key] = {"mean": float(values.mean()), "paired": list(paired(values, base[key]))}
        summary["agents"][agent] = row
        print(agent)
        for key, v in row.items():
            d, half = v["paired"]
            print(f"  {key:12s} {v['mean']:10.5f}  vs first {d:+.5f} ± {half:.5f}")
    save_summary(args.out, summary)


if __name__ == "__main__":
    main()
