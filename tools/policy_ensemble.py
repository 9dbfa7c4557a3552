"""Does a vote of several networks act better than each of them? Greedy AUC on fresh boxes episodes.

    python tools/policy_ensemble.py pretrained:boxes-n1 runs/a/checkpoint.ckpt \
        runs/b/checkpoint.ckpt --episodes 1000 --seed 15000000000 [--out FILE.json]

Every network runs the same one-robot episodes greedily, alone, then together: at
each step every network reads the same picture with its own LSTM state, and the robot
takes the move of the highest mean probability ("prob") or of the highest mean
log-probability ("logp"). Prints each AUC and the ensembles' paired differences to the
best single network (mean and 95% interval). The networks must see the same picture
(the first one's observation settings are used for all).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Optional

import numpy as np
from compare_agents import load, paired, save_summary
from deepig import _core


def run(policies: list, world: _core.World, episodes: int, seed: int, mode: str) -> np.ndarray:
    """Per-episode AUC of one network (mode "single") or of the vote of several."""
    out = np.empty(episodes)
    nt = world.config.nt
    for i in range(episodes):
        world.reset(seed + i)
        states = [p.initial_state(1) for p in policies]
        for _ in range(nt):
            obs = world.observations()
            logps = []
            for k, p in enumerate(policies):
                o = p.evaluate_outputs(obs, states[k])
                states[k] = (o["h"], o["c"])
                logps.append(np.asarray(o["log_probs"], dtype=float).reshape(-1))
            lp = np.array(logps)
            score = np.exp(lp).mean(0) if mode == "prob" else lp.mean(0)
            world.step(np.array([int(np.argmax(score))], dtype=np.int32))
        out[i] = world.auc
    return out


def main(argv: Optional[list[str]] = None) -> None:
    """Command line: see the module doc."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("agents", nargs="+", help="checkpoints or pretrained:NAME (two or more)")
    ap.add_argument("--episodes", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=15_000_000_000)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    if len(args.agents) < 2:
        ap.error("give two or more agents")
    policies = [load(a) for a in args.agents]
    world = _core.World(policies[0].env_config("boxes", num_robots=1))
    auc = {
        a: run([p], world, args.episodes, args.seed, "prob") for a, p in zip(args.agents, policies)
    }
    for a in args.agents:
        print(f"{a:60s} {auc[a].mean():7.3f}")
    best = min(args.agents, key=lambda a: auc[a].mean())
    summary: dict = {"episodes": args.episodes, "seed": args.seed, "single": {}, "ensemble": {}}
    for a in args.agents:
        summary["single"][a] = float(auc[a].mean())
    for mode in ("prob", "logp"):
        e = run(policies, world, args.episodes, args.seed, mode)
        d, half = paired(e, auc[best])
        summary["ensemble"][mode] = {"auc": float(e.mean()), "paired_to_best": [d, half]}
        print(f"ensemble ({mode}) {e.mean():7.3f}  vs best single ({best}) {d:+.3f} ± {half:.3f}")
    save_summary(args.out, summary)


if __name__ == "__main__":
    main()
