"""How often an agent's greedy move is a planner's, against how often the planner agrees
with itself (RESULTS.md, section 29).

    python tools/teacher_agreement.py pretrained:boxes-n1 [--planner posterior]
        [--samples 64] [--episodes 30] [--seed 18300000000]

On the agent's own greedy episodes of one-robot boxes, at every state before every cell
is measured, two copies of the planner with different seeds each choose a move. Prints
the share of states where the two copies agree (the planner's self-agreement: its ties
and, for the posterior planner, its sampling make it less than 1) and the share where
the agent's move is the first copy's. A student that matches a noisy teacher's most
likely move can agree with it at most about as often as the teacher agrees with itself.
"""

from __future__ import annotations

import argparse
from typing import Optional

import deepig
import numpy as np
from compare_agents import greedy_states


def agreement(
    agent: str, planner: str, samples: int, episodes: int, seed: int
) -> tuple[int, float, float]:
    """(states, planner self-agreement, agent-planner agreement) on the agent's episodes."""
    config, visits = greedy_states(agent, episodes, seed)
    options = {"samples": samples} if planner == "posterior" else {}
    first = deepig.planners.make(planner, seed=11, **options).core(config)
    second = deepig.planners.make(planner, seed=22, **options).core(config)
    same = agree = states = 0
    for _, world, action in visits:
        a1 = int(np.asarray(first.act(world))[0])
        a2 = int(np.asarray(second.act(world))[0])
        same += a1 == a2
        agree += action == a1
        states += 1
    return states, same / max(states, 1), agree / max(states, 1)


def main(argv: Optional[list[str]] = None) -> None:
    """Command line: see the module doc."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("agent", help="a checkpoint path or pretrained:NAME")
    ap.add_argument("--planner", default="posterior")
    ap.add_argument("--samples", type=int, default=64, help="posterior only")
    ap.add_argument("--episodes", type=int, default=30)
    ap.add_argument("--seed", type=int, default=18_300_000_000)
    args = ap.parse_args(argv)
    states, self_agree, agree = agreement(
        args.agent, args.planner, args.samples, args.episodes, args.seed
    )
    print(
        f"{args.agent}: {states} states; {args.planner} agrees with itself in {self_agree:.3f}, "
        f"the agent's greedy move is its move in {agree:.3f}"
    )


if __name__ == "__main__":
    main()
