"""Where in an episode an agent gains or loses its AUC against a reference method.

    python tools/auc_by_phase.py pretrained:boxes-n1 meander oracle --episodes 1000
    python tools/auc_by_phase.py runs/x/checkpoint.ckpt pretrained:boxes-n1 --reference \
        pretrained:boxes-n1 --window 10

Every method runs the same seeded episodes (``deepig.evaluate``; agents are checkpoints
or ``pretrained:NAME``, baselines by name). The episode is cut into windows of
``--window`` steps; for each window the table gives every method's mean NRMSE and the
part of its AUC earned there minus the reference's (negative: better than the
reference in that window). The windows' differences add up to the AUC difference.
"""

from __future__ import annotations

import argparse
import json

import deepig
import numpy as np

#: The first seed of the episodes, as tools/compare_agents.py's.
FRESH_SEED = 7_000_000_000


def by_phase(
    methods: list[str],
    reference: str,
    task: str,
    robots: int,
    episodes: int,
    seed: int,
    window: int,
) -> dict[str, object]:
    """Mean NRMSE and AUC difference to ``reference`` per window of steps."""
    names = list(dict.fromkeys([*methods, reference]))
    ev = deepig.evaluate(
        {n: n for n in names}, task=task, robots=robots, episodes=episodes, seed=seed
    )
    # nrmse[:, 0] is e_0 = 1 before any step; the AUC sums e_1 .. e_nt.
    curves = {n: np.asarray(ev[n].nrmse)[:, 1:] for n in names}
    nt = curves[reference].shape[1]
    rows = []
    for lo in range(0, nt, window):
        hi = min(lo + window, nt)
        row: dict[str, object] = {"steps": [lo + 1, hi]}
        ref = curves[reference][:, lo:hi].sum(axis=1)
        for n in names:
            part = curves[n][:, lo:hi]
            row[n] = {
                "nrmse": float(part.mean()),
                "auc_vs_reference": float((part.sum(axis=1) - ref).mean()),
            }
        rows.append(row)
    return {
        "task": task,
        "robots": robots,
        "episodes": episodes,
        "seed": seed,
        "reference": reference,
        "auc": {n: float(ev[n].auc_mean) for n in names},
        "windows": rows,
    }


def table(result: dict[str, object]) -> str:
    """The result as a markdown table."""
    names = list(result["auc"])
    ref = result["reference"]
    head = ["steps"] + [f"{n} NRMSE" for n in names]
    head += [f"{n} - {ref} (AUC)" for n in names if n != ref]
    lines = ["| " + " | ".join(head) + " |", "|---|" + "---:|" * (len(head) - 1)]
    for row in result["windows"]:
        cells = ["{}-{}".format(*row["steps"])]
        cells += [f"{row[n]['nrmse']:.3f}" for n in names]
        cells += [f"{row[n]['auc_vs_reference']:+.2f}" for n in names if n != ref]
        lines.append("| " + " | ".join(cells) + " |")
    total = ["AUC"] + [f"{result['auc'][n]:.1f}" for n in names]
    total += [f"{result['auc'][n] - result['auc'][ref]:+.2f}" for n in names if n != ref]
    lines.append("| " + " | ".join(total) + " |")
    return "\n".join(lines)


def main() -> None:
    """Prints the table (and writes the numbers as JSON with --json)."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("methods", nargs="+")
    p.add_argument("--reference", default="meander")
    p.add_argument("--task", default="boxes")
    p.add_argument("--robots", type=int, default=1)
    p.add_argument("--episodes", type=int, default=300)
    p.add_argument("--seed", type=int, default=FRESH_SEED)
    p.add_argument("--window", type=int, default=20)
    p.add_argument("--json", default=None)
    a = p.parse_args()
    if a.window < 1:
        p.error("--window must be >= 1")
    result = by_phase(a.methods, a.reference, a.task, a.robots, a.episodes, a.seed, a.window)
    print(table(result))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(result, f, indent=2)


if __name__ == "__main__":
    main()
