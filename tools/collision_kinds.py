"""How a multi-robot agent's collisions happen (issue 18): over greedy episodes on fresh
seeds, each step on which two robots share a cell is counted by how they got there:
both moved onto it, one moved onto the other's cell (which stayed), or they were on
one cell already and moved together ("stayed together"). Also: the share of episodes
with a collision, collision robot-steps per episode, and how long runs of colliding
steps last, and for the first meetings (both robots moved onto one cell) when in the
episode they happen and how sure each mover was of its move (the probability its policy
gave the action taken; every both-moved meeting counts, not only an episode's first):
a shared policy that is sure of a move into a cell another robot also enters did not
foresee the other's move. "first_meetings_one_unsure" is the share of those meetings
in which at least one mover gave its move less than 0.6.

    python tools/collision_kinds.py pretrained:boxes-n2 --robots 2 --episodes 300
    python tools/collision_kinds.py runs/s4/n2-ranked-long/checkpoint.ckpt --robots 2
"""

from __future__ import annotations

import argparse
import json
from typing import Callable, Optional

import numpy as np
from compare_agents import load
from deepig import _core

#: The first seed of the episodes, as tools/compare_agents.py's.
FRESH_SEED = 7_000_000_000


def analyse(agent: str, task: str, robots: int, episodes: int, seed: int) -> dict[str, object]:
    """The counts for one agent (a checkpoint or ``pretrained:NAME``)."""
    policy = load(agent)
    config = policy.env_config(task, num_robots=robots)
    world = _core.World(config)
    kinds = {"both_moved": 0, "onto_stationary": 0, "stayed_together": 0}
    runs: list[int] = []
    meet_t: list[int] = []
    meet_p: list[float] = []
    with_collision = 0
    robot_steps = 0
    for e in range(episodes):
        world.reset(seed + e)
        state = policy.initial_state(robots)
        prev = np.array(world.positions)
        run, had = 0, False
        while not world.truncated:
            h, c = state
            actions, h, c, _, log_probs = policy.core.act(world.observations(), h, c, True)
            state = (h, c)
            world.step(np.asarray(actions, dtype=np.int32))
            pos = np.array(world.positions)
            collided = np.array(world.collided, dtype=bool)
            if collided.any():
                had = True
                robot_steps += int(collided.sum())
                for i in range(robots):
                    for j in range(i + 1, robots):
                        if (pos[i] == pos[j]).all():
                            if (prev[i] == prev[j]).all():
                                kinds["stayed_together"] += 1
                            elif (prev[i] == pos[i]).all() or (prev[j] == pos[j]).all():
                                kinds["onto_stationary"] += 1
                            else:
                                kinds["both_moved"] += 1
                                meet_t.append(int(world.t))
                                for k in (i, j):
                                    meet_p.append(float(np.exp(log_probs[k, actions[k]])))
                run += 1
            elif run:
                runs.append(run)
                run = 0
            prev = pos
        if run:
            runs.append(run)
        with_collision += had
    sure = _share_both(meet_p, lambda p: p >= 0.6)  # both movers at least 0.6 sure
    return {
        "agent": agent,
        "others": config.others,
        "robots": robots,
        "episodes": episodes,
        "episodes_with_collision": with_collision / episodes,
        "collision_robot_steps_per_episode": robot_steps / episodes,
        "pair_steps": kinds,
        "run_mean": float(np.mean(runs)) if runs else 0.0,
        "run_max": max(runs) if runs else 0,
        "first_meeting_step_quartiles": _quartiles(meet_t),
        "first_meeting_p_move_quartiles": _quartiles(meet_p),
        "first_meetings_both_sure": _share_both(meet_p, lambda p: p > 0.9),
        "first_meetings_one_unsure": None if sure is None else 1.0 - sure,
    }


def _quartiles(values: list[float]) -> list[float]:
    """25th, 50th and 75th percentiles (empty for no values)."""
    return np.quantile(values, [0.25, 0.5, 0.75]).round(3).tolist() if values else []


def _share_both(p_moves: list[float], test: Callable[[float], bool]) -> Optional[float]:
    """Share of meetings (consecutive pairs of movers' probabilities) where both pass;
    None without meetings."""
    pairs = np.array(p_moves).reshape(-1, 2)
    return float(np.mean([test(a) and test(b) for a, b in pairs])) if len(pairs) else None


def main() -> None:
    """Prints the counts (and writes them as JSON with --json)."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("agent")
    p.add_argument("--task", default="boxes")
    p.add_argument("--robots", type=int, default=2)
    p.add_argument("--episodes", type=int, default=300)
    p.add_argument("--seed", type=int, default=FRESH_SEED)
    p.add_argument("--json", default=None)
    a = p.parse_args()
    result = analyse(a.agent, a.task, a.robots, a.episodes, a.seed)
    print(json.dumps(result, indent=2))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(result, f, indent=2)


if __name__ == "__main__":
    main()
