"""A planner that sees only what the robot measured and samples the boxes it implies.

    python tools/posterior_planner.py --episodes 1000 --samples 32 64 128 256 \
        --seed 18000000000 --numpy-episodes 300 --out docs/results/s18

How well can a robot do that sees only what it measured, as the learned agent does, but
reasons exactly about how the boxes task makes its fields (RESULTS.md, section 29)?

* **The posterior** (:class:`BoxPosterior`). The boxes generator draws N ~ U{2..5}
  boxes, each with sides U{1..4}, a position fully inside the grid and a height
  U(0.2, 1.0) A; the field is their maximum, floor 0, and a measurement is noise-free.
  Heights are continuous, so every distinct positive value measured is one box's
  height, and its box must cover every cell measured at that value and no cell measured
  lower. A box not yet seen, of height g, must cover no cell measured below g. Given
  the heights these conditions are independent between boxes, so the posterior is exact
  and sampled directly: N with weight P(N) N!/(N-k)! q^(N-k) (k boxes seen, q the
  chance that an unseen box fits), then each seen box's rectangle among those that fit,
  then each unseen box's height interval, height and rectangle.
* **The plan** (:func:`posterior_act`): the oracle's lookahead (``cpp/deepig/plan/
  oracle.cc``: every sequence of ``depth`` moves, scored by the discounted NRMSE
  reductions) on each of ``samples`` sampled fields, averaged; the robot takes the
  first move of the best average, replanning every step. Beyond the horizon each
  sequence adds ``discount^depth`` times the best cell off it, its samples' mean NRMSE
  reduction discounted by ``tail_discount`` per step from the sequence's end. Where no
  sequence gains on any sample, it heads for the cell of the largest expected gain
  discounted by distance.

The planner itself is C++ (``deepig.planners.make("posterior")``, docs/semantics.md's
baselines); this module's NumPy version is its prototype and an independent check of it
(``--numpy-episodes``). Prints each one's AUC against the meander, the oracle and
``--agent`` on the same episodes (seeds from ``--seed``), with the paired difference per
episode; ``--out`` writes ``posterior.json`` and the NRMSE curves.
"""

from __future__ import annotations

import argparse
import itertools
import math
from pathlib import Path
from typing import Optional

import deepig
import deepig.plots
import numpy as np
from compare_agents import paired, save_summary
from deepig import _core
from deepig.datasets import task_fields
from deepig.evaluate import MethodResult
from informed_planners import DC, DR, Act, run

#: Measured values closer than this are one box's height (measurements are noise-free).
SAME = 1e-9


class BoxPosterior:
    """The exact posterior of the boxes generator's field given noise-free measurements."""

    def __init__(self, config: _core.Config) -> None:
        if config.generator != "boxes" or config.noise_std != 0.0:
            raise ValueError("BoxPosterior needs generator 'boxes' and noise_std 0")
        rows, cols = config.rows, config.cols
        sr = rows / 10.0 if config.scale_with_grid else 1.0
        sc = cols / 10.0 if config.scale_with_grid else 1.0

        def sides(scale: float, limit: int) -> range:
            lo = min(max(round(config.box_side_min * scale), 1), limit)
            hi = max(lo, min(max(round(config.box_side_max * scale), 1), limit))
            return range(lo, hi + 1)

        hs, ws = sides(sr, rows), sides(sc, cols)
        masks, prior = [], []
        for h, w in itertools.product(hs, ws):
            for r0 in range(rows - h + 1):
                for c0 in range(cols - w + 1):
                    m = np.zeros((rows, cols), dtype=bool)
                    m[r0 : r0 + h, c0 : c0 + w] = True
                    masks.append(m.ravel())
                    prior.append(1.0 / (len(hs) * len(ws) * (rows - h + 1) * (cols - w + 1)))
        self.masks = np.array(masks)  # (rects, cells)
        self.maskf = self.masks.astype(np.float64)
        self.prior = np.array(prior)
        self.n_lo, self.n_hi = config.boxes_min, config.boxes_max
        self.h_lo = config.box_height_min * config.amplitude
        self.h_hi = config.box_height_max * config.amplitude

    def sample(
        self, meas: np.ndarray, vals: np.ndarray, k: int, rng: np.random.Generator
    ) -> np.ndarray:
        """``k`` fields (k, cells) from the posterior given the flat measured mask and
        values."""
        mv = vals[meas]
        heights = np.unique(np.round(mv[mv > SAME], 9))
        seen = []
        for h in heights:
            on = meas & (np.abs(vals - h) < 1e-6)
            below = meas & (vals < h - 1e-6)
            ok = (self.masks[:, on].all(axis=1)) & ~(self.masks[:, below].any(axis=1))
            w = self.prior * ok
            if w.sum() <= 0:
                raise ValueError(f"no box of height {h} fits the measurements")
            seen.append((h, w / w.sum()))
        # An unseen box: its height interval (between the seen heights) sets what it avoids.
        cuts = np.concatenate(
            [[self.h_lo], heights[(heights > self.h_lo) & (heights < self.h_hi)], [self.h_hi]]
        )
        span = self.h_hi - self.h_lo
        intervals = []
        for lo, hi in zip(cuts[:-1], cuts[1:]):
            below = meas & (vals < 0.5 * (lo + hi))
            ok = ~(self.masks[:, below].any(axis=1))
            w = self.prior * ok
            intervals.append((lo, hi, (hi - lo) / span * w.sum(), w))
        q = sum(x[2] for x in intervals)
        n_seen = len(seen)
        ns = np.arange(max(self.n_lo, n_seen), self.n_hi + 1)
        if len(ns) == 0:
            raise ValueError("more box heights measured than the generator makes")
        logw = np.array(
            [
                math.lgamma(n + 1)
                - math.lgamma(n - n_seen + 1)
                + (n - n_seen) * math.log(max(q, 1e-300))
                for n in ns
            ]
        )
        pn = np.exp(logw - logw.max())
        pn /= pn.sum()
        iw = np.array([x[2] for x in intervals])
        fields = np.zeros((k, meas.size))
        for s in range(k):
            f = fields[s]
            for h, w in seen:
                r = rng.choice(len(w), p=w)
                f[self.masks[r]] = np.maximum(f[self.masks[r]], h)
            extra = int(rng.choice(ns, p=pn)) - n_seen
            for _ in range(extra):
                lo, hi, _, w = intervals[rng.choice(len(intervals), p=iw / iw.sum())]
                g = rng.uniform(lo, hi)
                r = rng.choice(len(w), p=w / w.sum())
                f[self.masks[r]] = np.maximum(f[self.masks[r]], g)
        # Measured cells are known exactly (guards the rounding of seen heights).
        fields[:, meas] = vals[meas]
        return fields


def _paths(depth: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every sequence of ``depth`` moves: (paths, depth) row and column offsets from the
    start and whether each step is the path's first visit of its cell."""
    seqs = np.array(list(itertools.product(range(4), repeat=depth)))
    dr = np.cumsum(np.array(DR)[seqs], axis=1)
    dc = np.cumsum(np.array(DC)[seqs], axis=1)
    first = np.ones_like(dr, dtype=bool)
    for t in range(depth):
        for u in range(t):
            first[:, t] &= ~((dr[:, t] == dr[:, u]) & (dc[:, t] == dc[:, u]))
    # The start cell is already measured; a return to it gains nothing.
    first &= ~((dr == 0) & (dc == 0))
    return dr, dc, first


def posterior_act(
    post: BoxPosterior,
    config: _core.Config,
    samples: int,
    depth: int,
    discount: float,
    seed: int,
    tail: str = "none",
    tail_discount: float = 0.9,
    scale_blind: Optional[float] = None,
) -> Act:
    """The sampled-posterior lookahead (module doc) as a one-robot rule.

    ``scale_blind``: the planner sees the measured values only up to their scale, as
    the network's picture shows them (min-max normalised over the measured cells), and
    takes the tallest measured box to be this tall (the others in proportion)."""
    rows, cols, phi = config.rows, config.cols, config.phi
    dr, dc, first = _paths(depth)
    disc = discount ** np.arange(depth)
    rng = np.random.default_rng(seed)

    def act(world: _core.World, dist: np.ndarray) -> int:
        meas = (np.asarray(world.counts) > 0).ravel()
        vals = np.asarray(world.measured_means, dtype=np.float64).ravel()
        if scale_blind is not None:
            top = vals[meas].max() if meas.any() else 0.0
            if top > SAME:
                vals = vals * (scale_blind / top)
        fields = post.sample(meas, vals, samples, rng)
        sq = (fields - phi) ** 2  # (k, cells)
        norm = sq.sum(axis=1)
        gain = np.where(meas[None], 0.0, sq)
        sse0 = gain.sum(axis=1)
        r0, c0 = (int(x) for x in world.positions[0])
        rr, cc = r0 + dr, c0 + dc
        on = ((rr >= 0) & (rr < rows) & (cc >= 0) & (cc < cols)).all(axis=1)
        cells = np.clip(rr, 0, rows - 1) * cols + np.clip(cc, 0, cols - 1)
        g = gain[:, cells[on]] * first[on][None]  # (k, paths, depth)
        sse = sse0[:, None, None] - np.cumsum(g, axis=2)
        e = np.sqrt(np.maximum(sse, 0.0) / norm[:, None, None])
        e_prev = np.concatenate(
            [
                np.broadcast_to(np.sqrt(sse0 / norm)[:, None, None], (len(fields), e.shape[1], 1)),
                e[:, :, :-1],
            ],
            axis=2,
        )
        value = ((e_prev - e) * disc).sum(axis=2).mean(axis=0)  # (paths,)
        if tail != "none":
            # Beyond the horizon: each cell's expected NRMSE gain, discounted by its
            # distance from the path's end (the best cell, or all of them summed).
            cell_gain = (
                (np.sqrt(sse0)[:, None] - np.sqrt(np.maximum(sse0[:, None] - gain, 0)))
                / np.sqrt(norm)[:, None]
            ).mean(axis=0)
            ends = cells[on][:, -1]
            touched = np.zeros((len(ends), rows * cols), dtype=bool)
            np.put_along_axis(touched, cells[on], True, axis=1)
            w = tail_discount ** dist[ends] * ~touched * cell_gain[None]
            t = w.max(axis=1) if tail == "max" else w.sum(axis=1)
            value = value + discount**depth * t
        firsts = np.flatnonzero(on)
        move_of = np.argmax(
            np.stack([dr[:, 0] == DR[a] for a in range(4)])
            & np.stack([dc[:, 0] == DC[a] for a in range(4)]),
            axis=0,
        )
        best = np.full(4, -np.inf)
        for p, v in zip(firsts, value):
            best[move_of[p]] = max(best[move_of[p]], v)
        if best.max() > 1e-12:
            return int(np.argmax(best))
        # Nothing within reach: the best expected cell, discounted by distance.
        here = r0 * cols + c0
        d = dist[here]
        score = gain.mean(axis=0) * discount ** np.maximum(d - 1, 0) * (d > 0)
        goal = int(np.argmax(score))
        gr, gc = divmod(goal, cols)
        for a in range(4):
            r1, c1 = r0 + DR[a], c0 + DC[a]
            if 0 <= r1 < rows and 0 <= c1 < cols and abs(gr - r1) + abs(gc - c1) < d[goal]:
                return a
        return int(np.argmax(np.isfinite(best)))

    return act


def main(argv: Optional[list[str]] = None) -> None:
    """Command line: see the module doc."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--episodes", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=18_000_000_000)
    ap.add_argument("--agent", default="pretrained:boxes-n1")
    ap.add_argument("--samples", type=int, nargs="+", default=[32, 64, 128])
    ap.add_argument("--depth", type=int, default=4)
    ap.add_argument("--discount", type=float, default=0.9)
    ap.add_argument("--tail-discount", type=float, default=0.9)
    ap.add_argument(
        "--numpy-episodes",
        type=int,
        default=0,
        help="also run this NumPy prototype (64 samples) on the first N episodes",
    )
    ap.add_argument(
        "--scale-blind",
        type=float,
        default=None,
        help="with --numpy-episodes, also the prototype that sees the measured values only "
        "up to their scale and takes the tallest measured box to be this tall",
    )
    ap.add_argument("--out", type=Path, default=None, help="a folder: JSON and NRMSE figure")
    args = ap.parse_args(argv)

    config = deepig.make_config(**task_fields("boxes"), num_robots=1)
    methods: dict[str, object] = {"agent": args.agent, "meander": "meander", "oracle": "oracle"}
    for k in args.samples:
        methods[f"posterior ({k} samples)"] = deepig.planners.make(
            "posterior",
            samples=k,
            depth=args.depth,
            discount=args.discount,
            tail_discount=args.tail_discount,
            seed=1,
        )
    ev = deepig.evaluate(methods, task="boxes", robots=1, episodes=args.episodes, seed=args.seed)
    rows = []

    def report(label: str, m: MethodResult, agent: np.ndarray, meander: float) -> None:
        diff = paired(m.auc, agent) if label != "agent" else (0.0, 0.0)
        lo, hi = m.auc_ci95
        rows.append(
            {
                "method": label,
                "episodes": len(m.auc),
                "auc": m.auc_mean,
                "ci95": [lo, hi],
                "ratio_to_meander": m.auc_mean / meander,
                "paired_to_agent": diff,
                "seconds": m.seconds,
            }
        )
        print(
            f"{label:34s} {len(m.auc):5d} ep  AUC {m.auc_mean:6.2f} [{lo:.2f}, {hi:.2f}]  "
            f"/ meander {m.auc_mean / meander:.3f}  vs agent {diff[0]:+.2f} ± {diff[1]:.2f}",
            flush=True,
        )

    for label, m in ev.methods.items():
        report(label, m, ev["agent"].auc, ev["meander"].auc_mean)
    if args.numpy_episodes > 0:
        n = args.numpy_episodes
        post = BoxPosterior(config)
        # The prototype, and with --scale-blind the same one told only the values' scale.
        variants: list[tuple[str, Optional[float]]] = [("numpy prototype (64 samples)", None)]
        if args.scale_blind is not None:
            variants.append((f"numpy, scale-blind ({args.scale_blind})", args.scale_blind))
        numpy_runs = []
        for label, blind in variants:
            act = posterior_act(
                post,
                config,
                64,
                args.depth,
                args.discount,
                seed=args.seed,
                tail="max",
                tail_discount=args.tail_discount,
                scale_blind=blind,
            )
            m = run(label, act, config, n, args.seed)
            report(m.name, m, ev["agent"].auc[:n], float(ev["meander"].auc[:n].mean()))
            numpy_runs.append(m)
        if len(numpy_runs) == 2:
            diff = paired(numpy_runs[1].auc, numpy_runs[0].auc)
            print(f"scale-blind - prototype, paired: {diff[0]:+.2f} ± {diff[1]:.2f}")
    if args.out is not None:
        save_summary(
            args.out / "posterior.json",
            {
                "episodes": args.episodes,
                "seed": args.seed,
                "agent": args.agent,
                "depth": args.depth,
                "discount": args.discount,
                "tail_discount": args.tail_discount,
                "methods": rows,
            },
        )
        deepig.plots.plot_nrmse(
            ev,
            args.out / "posterior_nrmse.png",
            title=f"boxes, one robot, {args.episodes} fresh episodes",
            band=False,
        )
        print(f"wrote {args.out / 'posterior_nrmse.png'}")


if __name__ == "__main__":
    main()
