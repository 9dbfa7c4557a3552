"""How much of the return would a critic that sees the field explain, beyond the network's own?

    python tools/critic_headroom.py runs/a/checkpoint.ckpt --episodes 200 [--seed S]

A check made before building an asymmetric critic (RESULTS.md, Learning study, section
28). The network acts by sampling, as in training, on fresh one-robot boxes episodes
paid its training reward (the coverage bonus included); at every step it records its
own value V, a few privileged features of the state and the discounted return G that
followed (at the network's gamma). Then it fits G by least squares on V alone, on V plus
the features, and on the features alone, over the steps at least 40 before the
episode's end (their returns are not cut short by it), and prints the residual standard
deviations: the smaller the residual with the features, the more a critic given them
could lower the advantage's variance.

The features, from the true field P and the estimate z (squared errors s_i = (P_i -
z_i)^2, total S, robot at distance d_i from cell i): the NRMSE e_t; e_t * sum_i s_i
g^d_i / S for g in 0.5, 0.8, 0.95 (the error within reach); and the same with g = 0.8
for the cells ahead of each of the four moves (a quarter-plane cone each).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Optional

import numpy as np
from compare_agents import load, save_summary
from deepig import _core


def features(world: _core.World, rows: int, cols: int) -> list[float]:
    """The privileged features of the module doc for robot 0's current state."""
    rr, cc = np.mgrid[0:rows, 0:cols]
    truth = np.asarray(world.field).reshape(rows, cols)
    est = np.asarray(world.estimate).reshape(rows, cols)
    se = (truth - est) ** 2
    total = se.sum() + 1e-12
    e = world.nrmse
    r0, c0 = world.positions[0]
    d = np.abs(rr - r0) + np.abs(cc - c0)
    out = [e] + [e * (se * g**d).sum() / total for g in (0.5, 0.8, 0.95)]
    dr, dc = rr - r0, cc - c0
    cones = (
        dr < -np.abs(dc) + 0.5,
        dr > np.abs(dc) - 0.5,
        dc < -np.abs(dr) + 0.5,
        dc > np.abs(dr) - 0.5,
    )  # up, down, left, right
    out += [e * (se * 0.8**d * cone).sum() / total for cone in cones]
    return out


def main(argv: Optional[list[str]] = None) -> None:
    """Command line: see the module doc."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("agent", help="a full checkpoint (its value head is read)")
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--seed", type=int, default=16_000_000_000)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    policy = load(args.agent)
    trained = policy.metadata.get("env", {})
    gamma = float(policy.metadata.get("trainer", {}).get("gamma", 0.95))
    config = policy.env_config(
        "boxes", num_robots=1, coverage_bonus=float(trained.get("coverage_bonus", 0.0))
    )
    world = _core.World(config)
    nt, rows, cols = config.nt, config.rows, config.cols
    rng = np.random.default_rng(0)
    values, feats, returns, steps = [], [], [], []
    for i in range(args.episodes):
        world.reset(args.seed + i)
        state = policy.initial_state(1)
        rewards = []
        for t in range(nt):
            o = policy.evaluate_outputs(world.observations(), state)
            state = (o["h"], o["c"])
            p = np.exp(np.asarray(o["log_probs"], dtype=float).reshape(-1))
            values.append(float(np.asarray(o["value"]).reshape(-1)[0]))
            feats.append(features(world, rows, cols))
            world.step(np.array([rng.choice(len(p), p=p / p.sum())], dtype=np.int32))
            rewards.append(float(world.rewards[0]))
            steps.append(t)
        g, back = 0.0, []
        for r in reversed(rewards):
            g = r + gamma * g
            back.append(g)
        returns += back[::-1]
    v, f, g, t = (np.asarray(x, dtype=float) for x in (values, feats, returns, steps))
    keep = t < nt - 40

    def residual(x: np.ndarray) -> float:
        a = np.column_stack([np.ones(len(x)), x])[keep]
        beta, *_ = np.linalg.lstsq(a, g[keep], rcond=None)
        return float(np.std(g[keep] - a @ beta))

    summary = {
        "agent": args.agent,
        "episodes": args.episodes,
        "seed": args.seed,
        "gamma": gamma,
        "return_std": float(g[keep].std()),
        "critic_rms_error": float(np.sqrt(np.mean((g - v)[keep] ** 2))),
        "residual_on_value": residual(v[:, None]),
        "residual_on_value_and_nrmse": residual(np.column_stack([v, f[:, 0]])),
        "residual_on_value_and_features": residual(np.column_stack([v, f])),
        "residual_on_features": residual(f),
    }
    for k, val in summary.items():
        print(f"{k:32s} {val}")
    save_summary(args.out, summary)


if __name__ == "__main__":
    main()
