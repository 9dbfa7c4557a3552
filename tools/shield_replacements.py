"""How often the collision shield steps in: per episode, the robot-steps whose action it
replaced, for the shipped N-robot agents (docs/semantics.md, "Collision shield").

    python tools/shield_replacements.py --robots 2 3 4 --episodes 200 \
        --json docs/results/s8/shield_replacements.json
    python tools/shield_replacements.py --robots 2 3 4 --episodes 200 --rule positions \
        --json docs/results/s9/shield_replacements_positions.json

Each episode runs the shielded agent on a World; at every step the unshielded choice of
the same network on the same observation and state is compared with the shielded one.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import deepig
import numpy as np
from compare_agents import load
from deepig.policy import SHIELD_RULES

#: The comparison episodes' first seed (tools/compare_agents.py's FRESH_SEED).
FRESH_SEED = 7_000_000_000


def replacements(
    agent: str, robots: int, episodes: int, seed: int, rule: str = "intent"
) -> dict[str, object]:
    """Mean replaced robot-steps per episode and the share of episodes with one."""
    policy = load(agent)
    shielded, plain = policy.with_shield(True, rule), policy.with_shield(False)
    cfg = shielded.env_config("boxes", num_robots=robots)
    counts = []
    for i in range(episodes):
        world = deepig.World(cfg)
        world.reset(seed + i)
        state = shielded.initial_state(robots)
        replaced = 0
        while not world.truncated:
            obs = world.observations()
            unshielded, _ = plain.act(obs, state)
            actions, state = shielded.act(obs, state, world=world)
            replaced += int((actions != unshielded).sum())
            world.step(np.asarray(actions, np.int32))
        counts.append(replaced)
    c = np.asarray(counts)
    return {
        "agent": agent,
        "robots": robots,
        "shield_rule": rule,
        "episodes": episodes,
        "replacements_per_episode": float(c.mean()),
        "episodes_with_a_replacement": float((c > 0).mean()),
    }


def main() -> None:
    """Command-line entry point."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--robots", type=int, nargs="+", default=[2, 3, 4])
    p.add_argument("--agent", default=None, help="default: pretrained:boxes-nN for each N")
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--seed", type=int, default=FRESH_SEED)
    p.add_argument("--rule", choices=list(SHIELD_RULES), default="intent")
    p.add_argument("--json", type=Path)
    args = p.parse_args()
    out = {}
    for n in args.robots:
        agent = args.agent or f"pretrained:boxes-n{n}"
        out[str(n)] = replacements(agent, n, args.episodes, args.seed, args.rule)
        print(json.dumps(out[str(n)]), flush=True)
    if args.json:
        args.json.write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
