"""Hand-written planners that know the boxes generator's statistics, against the agent.

    python tools/informed_planners.py --episodes 1000 --out docs/results/s14/informed

How good can a robot be that sees only what it measured, as the learned agent does, but
knows how the boxes task makes its fields? This tool answers with three planners built
on one model of an unmeasured cell (RESULTS.md, section 25):

* the model, fitted on ``--fit-fields`` fresh fields of the task (seeds from
  ``--fit-seed``, never the evaluation's): the chance that a cell lies on a box, by its
  position (boxes sit fully inside the grid, so the centre is raised three to six times
  as often as a corner); that chance next to a measured box cell, and the factor by which
  every measured floor neighbour lowers it; the mean of ``(h - phi)^2`` over box cells.
  A cell's value is its expected squared-error reduction, ``p (h - phi)^2 + (1 - p)
  phi^2``, with ``h`` the tallest measured box neighbour (else the mean).
* ``greedy``: the move whose cell is worth most plus, discounted by ``gamma`` per step
  from there, the best unmeasured target; ``greedy-step``: the same, but the cell
  stepped onto also competes as that target (it then counts twice); ``--immediate W``
  adds ``greedy`` with the cell stepped onto weighted ``W``.
* ``expectimax``: ``depth`` moves of lookahead that branch on whether each newly
  measured cell is a box or floor, update its neighbours' values, and end in the best
  discounted target.

Each runs in Python on ``deepig.World`` on the same fresh episodes as
``tools/compare_agents.py`` (seeds 7e9 + i); ``deepig.evaluate`` runs ``--agent``, the
meander and the oracle there. Prints each method's AUC, its ratio to the meander and
the paired difference to ``--agent``; ``--out`` writes ``informed.json`` and the NRMSE
curves (``deepig.plots.plot_nrmse``).
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Optional

import deepig
import deepig.plots
import numpy as np
from compare_agents import greedy_states, paired
from deepig import _core
from deepig.datasets import task_fields
from deepig.evaluate import MethodResult

#: The first seed of the episodes, as tools/compare_agents.py's.
FRESH_SEED = 7_000_000_000
#: The first seed of the fields the model is fitted on (disjoint from every evaluation).
FIT_SEED = 9_000_000_000
#: Moves in the World's action order: up, left, down, right.
DR = (-1, 0, 1, 0)
DC = (0, -1, 0, 1)
#: A one-robot rule: the move for a World's robot 0 (``dist``: :func:`_distances`).
Act = Callable[[_core.World, np.ndarray], Any]
#: A rule's best moves from a state (all that tie), in action order.
Moves = Callable[[_core.World, np.ndarray], list[int]]


@dataclass
class BoxModel:
    """What a robot that knows the generator expects of an unmeasured cell."""

    prior: np.ndarray  # (rows, cols) P(cell on a box)
    p_next_to_box: float  # P(box | a 4-neighbour is a box)
    floor_ratio: float  # P(box | a floor 4-neighbour) / P(box), once per such neighbour
    box_sq: float  # E[(h - phi)^2] over box cells
    phi: float

    def cell(self, meas: np.ndarray, vals: np.ndarray, r: int, c: int) -> tuple[float, float]:
        """``(p_box, (h - phi)^2 if a box)`` of the unmeasured cell ``(r, c)``."""
        rows, cols = meas.shape
        floors, tallest = 0, 0.0
        for a in range(4):
            rr, cc = r + DR[a], c + DC[a]
            if 0 <= rr < rows and 0 <= cc < cols and meas[rr, cc]:
                if vals[rr, cc] > 0:
                    tallest = max(tallest, float(vals[rr, cc]))
                else:
                    floors += 1
        if tallest > 0:
            return self.p_next_to_box, (tallest - self.phi) ** 2
        return float(self.prior[r, c]) * self.floor_ratio**floors, self.box_sq

    def value(self, p: float, box_sq: float) -> float:
        """Expected squared-error reduction of measuring a cell: box or floor (0)."""
        return p * box_sq + (1.0 - p) * self.phi**2

    def values(self, meas: np.ndarray, vals: np.ndarray) -> tuple[np.ndarray, dict]:
        """Every cell's value (0 where measured) and ``{flat index: (p, box_sq)}``."""
        rows, cols = meas.shape
        v = np.zeros((rows, cols))
        cells = {}
        for r in range(rows):
            for c in range(cols):
                if not meas[r, c]:
                    cells[r * cols + c] = self.cell(meas, vals, r, c)
                    v[r, c] = self.value(*cells[r * cols + c])
        return v, cells


def fit(config: _core.Config, fields: int, seed: int) -> BoxModel:
    """The model's statistics from ``fields`` fresh fields (box cells: value > 0)."""
    world = _core.World(config)
    stack = []
    for i in range(fields):
        world.reset(seed + i)
        stack.append(np.array(world.field, copy=True))
    f = np.array(stack)
    box = f > 0
    pairs = [(box[:, :, 1:], box[:, :, :-1]), (box[:, 1:, :], box[:, :-1, :])]
    cell = np.concatenate([np.concatenate([a.ravel(), b.ravel()]) for a, b in pairs])
    nb = np.concatenate([np.concatenate([b.ravel(), a.ravel()]) for a, b in pairs])
    p_box = box.mean()
    # How much one measured floor neighbour lowers the chance (a ratio of probabilities).
    p_box_next_to_floor = (~nb & cell).sum() / (~nb).sum()
    prior = np.clip(box.mean(axis=0), 1e-3, 1 - 1e-3)
    return BoxModel(
        prior=prior,
        p_next_to_box=float((nb & cell).sum() / nb.sum()),
        floor_ratio=float(p_box_next_to_floor / p_box),
        box_sq=float(((f[box] - config.phi) ** 2).mean()) if p_box > 0 else 0.0,
        phi=float(config.phi),
    )


def _distances(rows: int, cols: int) -> np.ndarray:
    """(cells, cells) Manhattan distances between flat cell indices."""
    rr, cc = np.mgrid[0:rows, 0:cols]
    r, c = rr.ravel(), cc.ravel()
    return np.abs(r[:, None] - r[None]) + np.abs(c[:, None] - c[None])


def greedy_moves(
    model: BoxModel, gamma: float, step_as_target: bool = True, immediate: float = 1.0
) -> Moves:
    """The one-step planner's best moves, in action order: ``immediate`` x the value of
    the cell stepped onto, plus the best target anywhere else discounted by ``gamma`` per
    step from there.

    ``step_as_target``: the cell stepped onto also competes as that target, so a move
    onto a cell worth more than every discounted target counts it twice (RESULTS.md
    section 25: the better rule, by 2-3 AUC)."""

    def moves(world: _core.World, dist: np.ndarray) -> list[int]:
        meas = np.asarray(world.counts) > 0
        v, _ = model.values(meas, np.asarray(world.measured_means))
        rows, cols = meas.shape
        r0, c0 = (int(x) for x in world.positions[0])
        scores = {}
        for a in range(4):
            r1, c1 = r0 + DR[a], c0 + DC[a]
            if not (0 <= r1 < rows and 0 <= c1 < cols):
                continue
            there = dist[r1 * cols + c1]
            # A target is worth gamma^(steps to it after this move).
            reach = (there >= 0) if step_as_target else (there > 0)
            tail = (v.ravel() * gamma**there * reach).max()
            scores[a] = immediate * v[r1, c1] + tail
        best = max(scores.values())
        return [a for a, x in scores.items() if x >= best - 1e-12]

    return moves


def greedy(
    model: BoxModel, gamma: float, step_as_target: bool = True, immediate: float = 1.0
) -> Act:
    """The one-step planner (:func:`greedy_moves`): the first of its best moves."""
    moves = greedy_moves(model, gamma, step_as_target, immediate)

    def act(world: _core.World, dist: np.ndarray) -> int:
        return moves(world, dist)[0]

    return act


def expectimax(model: BoxModel, depth: int, gamma: float) -> Act:
    """Lookahead that branches on box / floor for every cell it would measure."""

    def act(world: _core.World, dist: np.ndarray) -> int:
        meas = (np.asarray(world.counts) > 0).copy()
        vals = np.array(world.measured_means, copy=True)
        rows, cols = meas.shape
        v, cells = model.values(meas, vals)
        gpow = gamma ** np.maximum(np.arange(rows + cols) - 1, 0) * (np.arange(rows + cols) > 0)

        def search(pos: int, left: int) -> tuple[float, int]:
            if left == 0:
                return float((v.ravel() * gpow[dist[pos]]).max()), -1
            r0, c0 = divmod(pos, cols)
            best, choice = -1.0, 0
            for a in range(4):
                r1, c1 = r0 + DR[a], c0 + DC[a]
                if not (0 <= r1 < rows and 0 <= c1 < cols):
                    continue
                nxt = r1 * cols + c1
                if meas[r1, c1]:
                    score = gamma * search(nxt, left - 1)[0]
                else:
                    p, box_sq = cells[nxt]
                    score = 0.0
                    for is_box, weight in ((True, p), (False, 1.0 - p)):
                        if weight < 1e-6:
                            continue
                        h = np.sqrt(box_sq) + model.phi if is_box else 0.0
                        before = vals[r1, c1]
                        meas[r1, c1], vals[r1, c1] = True, h
                        saved = {nxt: (cells[nxt], v.flat[nxt])}
                        v.flat[nxt] = 0.0
                        for a2 in range(4):
                            rr, cc = r1 + DR[a2], c1 + DC[a2]
                            if 0 <= rr < rows and 0 <= cc < cols and not meas[rr, cc]:
                                q = rr * cols + cc
                                saved[q] = (cells[q], v.flat[q])
                                cells[q] = model.cell(meas, vals, rr, cc)
                                v.flat[q] = model.value(*cells[q])
                        gain = (h - model.phi) ** 2
                        score += weight * (gain + gamma * search(nxt, left - 1)[0])
                        for q, (cq, vq) in saved.items():
                            cells[q], v.flat[q] = cq, vq
                        meas[r1, c1], vals[r1, c1] = False, before
                if score > best + 1e-12:
                    best, choice = score, a
            return best, choice

        r0, c0 = (int(x) for x in world.positions[0])
        return search(r0 * cols + c0, depth)[1]

    return act


def run(name: str, act: Act, config: _core.Config, episodes: int, seed: int) -> MethodResult:
    """``act`` on episodes ``seed + i`` of a one-robot ``World``: a MethodResult."""
    world = _core.World(config)
    dist = _distances(config.rows, config.cols)
    nt = config.nt
    nrmse = np.empty((episodes, nt + 1))
    auc, cover = np.empty(episodes), np.full(episodes, -1, dtype=np.int32)
    coverage = np.empty(episodes)
    start = time.perf_counter()
    for i in range(episodes):
        world.reset(seed + i)
        nrmse[i, 0] = world.nrmse
        for t in range(1, nt + 1):
            world.step(np.array([act(world, dist)], dtype=np.int32))
            nrmse[i, t] = world.nrmse
            if cover[i] < 0 and world.coverage >= 1.0:
                cover[i] = t
        auc[i], coverage[i] = world.auc, world.coverage
    return MethodResult(
        name=name,
        kind="planner",
        nrmse=nrmse,
        auc=auc,
        collisions=np.zeros(episodes, dtype=np.int32),
        coverage=coverage,
        cover_step=cover,
        seconds=time.perf_counter() - start,
    )


def agreement(
    agent: str, best: Moves, episodes: int, seed: int, window: int = 35
) -> list[float]:
    """On the agent's own episodes (greedy), the share of its moves that are among the
    best moves ``best`` gives (a :func:`greedy_moves` rule) from the same state, per window of
    ``window`` steps; steps after every cell was measured (where every move ties at 0)
    are left out."""
    config, visits = greedy_states(agent, episodes, seed)
    dist = _distances(config.rows, config.cols)
    same, counted = np.zeros(config.nt), np.zeros(config.nt)
    for t, world, action in visits:
        counted[t] += 1
        same[t] += action in best(world, dist)
    return [
        float(same[k : k + window].sum() / max(counted[k : k + window].sum(), 1))
        for k in range(0, config.nt, window)
    ]


def main(argv: Optional[list[str]] = None) -> None:
    """Command line: see the module doc."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--episodes", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=FRESH_SEED)
    ap.add_argument("--agent", default="pretrained:boxes-n1")
    ap.add_argument("--fit-fields", type=int, default=3000)
    ap.add_argument("--fit-seed", type=int, default=FIT_SEED)
    ap.add_argument("--gamma", type=float, nargs="+", default=[0.7], help="greedy discounts")
    ap.add_argument("--immediate", type=float, nargs="*", default=[], help="greedy weights")
    ap.add_argument("--depth", type=int, default=3, help="expectimax lookahead (0: skip)")
    ap.add_argument("--expectimax-gamma", type=float, default=0.8)
    ap.add_argument(
        "--agreement", type=int, default=0, help="episodes for the move agreement (0: skip)"
    )
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)

    config = deepig.make_config(**task_fields("boxes"), num_robots=1)
    model = fit(config, args.fit_fields, args.fit_seed)
    print(
        f"model from {args.fit_fields} fields: P(box) {model.prior.mean():.3f} "
        f"(corner {model.prior[0, 0]:.3f}, centre {model.prior.max():.3f}), "
        f"P(box | box neighbour) {model.p_next_to_box:.3f}, floor neighbour ratio "
        f"{model.floor_ratio:.3f}, E[(h - phi)^2 | box] {model.box_sq:.2f}",
        flush=True,
    )
    ev = deepig.evaluate(
        {"agent": args.agent, "meander": "meander", "oracle": "oracle"},
        task="boxes",
        robots=1,
        episodes=args.episodes,
        seed=args.seed,
    )
    planners: dict[str, Act] = {}
    rules: dict[str, Moves] = {}  # the greedy rules' best moves, for --agreement
    for g in args.gamma:
        for label, step in ((f"greedy-step (gamma {g})", True), (f"greedy (gamma {g})", False)):
            rules[label] = greedy_moves(model, g, step_as_target=step)
            planners[label] = greedy(model, g, step_as_target=step)
    for w in args.immediate:
        label = f"greedy (gamma {args.gamma[0]}, immediate x{w})"
        rules[label] = greedy_moves(model, args.gamma[0], step_as_target=False, immediate=w)
        planners[label] = greedy(model, args.gamma[0], step_as_target=False, immediate=w)
    if args.depth > 0:
        label = f"expectimax (depth {args.depth}, gamma {args.expectimax_gamma})"
        planners[label] = expectimax(model, args.depth, args.expectimax_gamma)
    for label, act in planners.items():
        ev.methods[label] = run(label, act, config, args.episodes, args.seed)
        print(f"{label}: {ev.methods[label].seconds:.0f} s", flush=True)
    meander = ev["meander"].auc_mean
    agent = ev["agent"].auc
    rows = []
    for label, m in ev.methods.items():
        diff = paired(m.auc, agent) if label != "agent" else (0.0, 0.0)
        lo, hi = m.auc_ci95
        rows.append(
            {
                "method": label,
                "auc": m.auc_mean,
                "ci95": [lo, hi],
                "ratio_to_meander": m.auc_mean / meander,
                "paired_to_agent": diff,
                "cover_rate": float((m.cover_step >= 0).mean()),
            }
        )
        print(
            f"{label:40s} AUC {m.auc_mean:6.2f} [{lo:.2f}, {hi:.2f}]  / meander "
            f"{m.auc_mean / meander:.3f}  vs agent {diff[0]:+.2f} ± {diff[1]:.2f}"
        )
    agree = {}
    if args.agreement > 0:
        for label, best in rules.items():
            agree[label] = agreement(args.agent, best, args.agreement, args.seed)
            shares = ", ".join(f"{x:.2f}" for x in agree[label])
            print(f"{label}: share of the agent's moves among its best, per 35 steps: {shares}")
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        record = {
            "episodes": args.episodes,
            "seed": args.seed,
            "agent": args.agent,
            "fit_fields": args.fit_fields,
            "fit_seed": args.fit_seed,
            "model": {
                "prior": model.prior.tolist(),
                "p_next_to_box": model.p_next_to_box,
                "floor_ratio": model.floor_ratio,
                "box_sq": model.box_sq,
            },
            "methods": rows,
            "agreement_episodes": args.agreement,
            "agreement_per_35_steps": agree,
        }
        (args.out / "informed.json").write_text(json.dumps(record, indent=1))
        deepig.plots.plot_nrmse(
            ev,
            args.out / "informed_nrmse.png",
            methods=["agent", "meander", "oracle", *planners],
            title=f"boxes, one robot, {args.episodes} fresh episodes",
            band=False,
        )
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
