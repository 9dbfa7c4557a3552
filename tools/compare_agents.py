"""Compares a candidate agent with the one it would replace, on fresh episodes.

    python tools/compare_agents.py runs/s3/terrain-n1/checkpoint.ckpt pretrained:terrain-n1 \
        --task terrain --episodes 1000 [--estimator gp] [--robots 1] [--baselines meander]

Every method runs the same episodes (seeds from ``--seed``, by default a block no
evaluation in RESULTS.md uses). Prints each method's AUC (mean, 95% CI), collision rate
and, for the candidate against the incumbent, the paired difference of AUC per episode
(mean and 95% interval): the rule for shipping an agent is a negative interval
(docs/training.md, "Shipped agents").
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Iterator, Optional

import deepig
import numpy as np
from deepig import _core

#: The first seed of the comparison episodes: disjoint from the trainers' held-out
#: seeds (1e9 + 7 + i) and RESULTS.md's (3 000 000 019 + i).
FRESH_SEED = 7_000_000_000


def load(agent: str) -> deepig.Policy:
    """A checkpoint path or ``pretrained:NAME``: the agent arguments of the tools."""
    if agent.startswith("pretrained:"):
        return deepig.shipped.load_named(agent.split(":", 1)[1])
    return deepig.Policy.load(agent)


def greedy_states(
    agent: str, episodes: int, seed: int
) -> tuple[_core.Config, Iterator[tuple[int, _core.World, int]]]:
    """The agent's own greedy episodes of one-robot boxes (seeds ``seed + i``): its world
    config, and (t, world, the agent's move) at every state before every cell is measured
    (where every move ties at 0). The world is stepped by the agent's move after each
    item, so a caller reads the world before taking the next."""
    policy = load(agent)
    config = policy.env_config("boxes", num_robots=1)

    def states() -> Iterator[tuple[int, _core.World, int]]:
        world = _core.World(config)
        for i in range(episodes):
            world.reset(seed + i)
            state = policy.initial_state(1)
            for t in range(config.nt):
                actions, state = policy.act(world.observations(), state, greedy=True)
                if world.coverage < 1.0:
                    yield t, world, int(actions[0])
                world.step(np.asarray(actions, dtype=np.int32))

    return config, states()


def paired(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Mean and 95% half-width of ``a - b`` per episode (0 for one episode)."""
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    half = 1.96 * float(np.std(d, ddof=1)) / np.sqrt(len(d)) if len(d) > 1 else 0.0
    return float(d.mean()), half


def save_summary(out: Optional[Path], summary: dict) -> None:
    """Writes a tool's summary as JSON to ``out`` (its folder made), unless ``out`` is
    None, and says so: the ``--out`` of the tools that import this one."""
    if out is None:
        return
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(summary, indent=1))
    print(f"wrote {out}")


def compare(
    candidate: str,
    incumbent: str,
    task: str,
    robots: int,
    episodes: int,
    seed: int,
    baselines: list[str],
    greedy: bool,
    shield: Optional[bool] = None,
    **config: object,
) -> dict[str, object]:
    """Evaluates the methods on one set of episodes; returns the summary printed.
    ``shield``: both agents with the collision shield on (True) or off (False); None:
    each as saved (on for one trained through the shield)."""
    methods = {"candidate": candidate, "incumbent": incumbent}
    methods.update({b: b for b in baselines})
    ev = deepig.evaluate(
        methods,
        task=task,
        robots=robots,
        episodes=episodes,
        seed=seed,
        greedy=greedy,
        shield=shield,
        **config,
    )
    summary: dict[str, object] = {
        "task": task,
        "robots": robots,
        "episodes": episodes,
        "seed": seed,
        "greedy": greedy,
        "shield": {None: "as saved", True: "on", False: "off"}[shield],
        "config": config,
    }
    for name in ev.names:
        m = ev[name]
        summary[name] = {
            "auc_mean": m.auc_mean,
            "auc_ci95": list(m.auc_ci95),
            "collision_rate": float(m.collision_rate),
        }
    mean, half = paired(ev["candidate"].auc, ev["incumbent"].auc)
    summary["paired_difference"] = {"mean": mean, "ci95_half": half}
    return summary


def main() -> None:
    """Command-line entry point."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("candidate", help="a checkpoint path or pretrained:NAME")
    p.add_argument("incumbent", help="a checkpoint path or pretrained:NAME")
    p.add_argument("--task", default="boxes")
    p.add_argument("--robots", type=int, default=1)
    p.add_argument("--episodes", type=int, default=1000)
    p.add_argument("--seed", type=int, default=FRESH_SEED)
    p.add_argument("--estimator", choices=["mean", "gp"], default=None)
    p.add_argument("--sampled", action="store_true", help="sampled actions (default greedy)")
    p.add_argument("--baselines", nargs="*", default=["meander"])
    p.add_argument(
        "--shield",
        choices=["saved", "on", "off"],
        default="saved",
        help="the collision shield for both agents: each as saved (default), on or off",
    )
    p.add_argument("--json", type=Path, help="also write the summary here")
    args = p.parse_args()
    config = {"estimator": args.estimator} if args.estimator else {}
    s = compare(
        args.candidate,
        args.incumbent,
        args.task,
        args.robots,
        args.episodes,
        args.seed,
        args.baselines,
        not args.sampled,
        {"saved": None, "on": True, "off": False}[args.shield],
        **config,
    )
    print(
        f"{args.task}, N={args.robots}, {args.episodes} episodes from seed {args.seed}"
        f"{', estimator ' + args.estimator if args.estimator else ''}"
        f"{', sampled' if args.sampled else ', greedy'}"
        f"{'' if args.shield == 'saved' else ', shield ' + args.shield}"
    )
    for name in ["candidate", "incumbent", *args.baselines]:
        m = s[name]
        lo, hi = m["auc_ci95"]
        print(
            f"  {name:>10}: AUC {m['auc_mean']:7.2f} [{lo:.2f}, {hi:.2f}]  "
            f"collisions in {100 * m['collision_rate']:.1f}% of episodes"
        )
    d = s["paired_difference"]
    print(f"  candidate - incumbent, paired: {d['mean']:+.2f} ± {d['ci95_half']:.2f} (95%)")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(s, indent=2) + "\n")


if __name__ == "__main__":
    main()
