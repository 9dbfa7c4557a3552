"""Measures weight averaging on one run's snapshots (RESULTS.md, Learning study, section 19).

    python tools/swa_study.py runs/s10/n1-swa-lr3e5/snaps --incumbent pretrained:boxes-n1 \
        --episodes 1000 --members 300 --windows 5 10 20 40 0 --json docs/results/s10/swa_lr3e5.json

On one set of fresh episodes: the incumbent; the average of the last K snapshots for each
``--windows`` K (0: all of them), paired against the incumbent; and each snapshot alone
on the first ``--members`` of those episodes (the spread the average is compared with, on
the same episodes).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import deepig
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from average_weights import average, checkpoint_steps  # noqa: E402
from compare_agents import FRESH_SEED  # noqa: E402


def paired(a: np.ndarray, b: np.ndarray) -> dict[str, float]:
    """Mean and 95% half-width of the per-episode difference a - b."""
    d = a - b
    return {"mean": float(d.mean()), "ci95_half": float(1.96 * d.std(ddof=1) / np.sqrt(d.size))}


def main() -> None:
    """Command-line entry point."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("snaps", type=Path, help="a folder of checkpoints (ordered by agent-steps)")
    p.add_argument("--incumbent", default="pretrained:boxes-n1")
    p.add_argument("--task", default="boxes")
    p.add_argument("--robots", type=int, default=1)
    p.add_argument("--episodes", type=int, default=1000)
    p.add_argument("--members", type=int, default=300, help="episodes for each snapshot alone")
    p.add_argument("--windows", type=int, nargs="+", default=[5, 10, 20, 0])
    p.add_argument("--seed", type=int, default=FRESH_SEED)
    p.add_argument("--json", type=Path)
    args = p.parse_args()
    if not 1 <= args.members <= args.episodes:
        p.error(f"--members must be in [1, --episodes = {args.episodes}], got {args.members}")
    steps = {s: checkpoint_steps(s) for s in args.snaps.glob("*.ckpt")}
    snaps = sorted(steps, key=steps.__getitem__)  # training order
    if not snaps:
        raise SystemExit(f"snaps: no checkpoints in {args.snaps}")
    with tempfile.TemporaryDirectory() as tmp:
        methods: dict[str, str] = {"incumbent": args.incumbent}
        # Each window once: K = 0 and every K beyond the count are the whole run.
        sizes = sorted({len(snaps) if k <= 0 or k >= len(snaps) else k for k in args.windows})
        for k in sizes:
            window = snaps[-k:]
            path = Path(tmp) / f"avg{k}.ckpt"
            average(window).save(path)
            methods[f"average of last {len(window)}"] = str(path)
        methods["last snapshot"] = str(snaps[-1])
        ev = deepig.evaluate(
            methods, task=args.task, robots=args.robots, episodes=args.episodes, seed=args.seed
        )
        inc = ev["incumbent"].auc
        out: dict[str, object] = {"snaps": str(args.snaps), "count": len(snaps)}
        out["episodes"] = args.episodes
        out["seed"] = args.seed
        rows = {}
        for name in ev.names:
            rows[name] = {
                "auc_mean": ev[name].auc_mean,
                "paired_vs_incumbent": paired(ev[name].auc, inc),
            }
            d = rows[name]["paired_vs_incumbent"]
            print(
                f"{name:>22}: AUC {ev[name].auc_mean:6.2f}  vs incumbent"
                f" {d['mean']:+.2f} ± {d['ci95_half']:.2f}"
            )
        out["methods"] = rows
        members = deepig.evaluate(
            {s.stem: str(s) for s in snaps},
            task=args.task,
            robots=args.robots,
            episodes=args.members,
            seed=args.seed,
        )
        inc_m = inc[: args.members]
        member_rows = []
        for s in snaps:
            a = members[s.stem].auc
            member_rows.append(
                {
                    "snapshot": s.name,
                    "env_steps": steps[s],
                    "auc_mean": float(a.mean()),
                    "vs_incumbent": float((a - inc_m).mean()),
                }
            )
        # The averages on the members' episodes (the first --members of the same block):
        # the comparison with the snapshots alone is paired on the same episodes.
        for name in ev.names:
            rows[name]["vs_incumbent_on_member_episodes"] = float(
                (ev[name].auc[: args.members] - inc_m).mean()
            )
            print(
                f"{name:>22}: vs incumbent on the members' {args.members} episodes"
                f" {rows[name]['vs_incumbent_on_member_episodes']:+.2f}"
            )
        diffs = np.array([r["vs_incumbent"] for r in member_rows])
        print(
            f"snapshots alone ({args.members} episodes): vs incumbent mean {diffs.mean():+.2f}, "
            f"sd {diffs.std(ddof=1):.2f}, best {diffs.min():+.2f}, worst {diffs.max():+.2f}"
        )
        out["members"] = member_rows
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
