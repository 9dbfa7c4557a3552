"""Ships the fourteenth session's teacher lineage as boxes-n1 (RESULTS.md section 25).

    python tools/ship_teacher_lineage.py

A record of how the shipped ``boxes-n1`` was put together from six runs under
runs/s13/ (gitignored), each resumed from the previous one's full checkpoint, so the
counters go on: the last run's checkpoint and config, the six learning curves joined
(each resumed run without its first row, the start's evaluation), published with
tools/publish_pretrained.py, and the stages written into boxes-n1.json.
"""

from __future__ import annotations

import csv
import json
import shutil
import sys
from pathlib import Path

sys.path.insert(0, "tools")
import deepig
from publish_pretrained import publish

chain = [
    "n1-imit1-scratch",
    "n1-imit1-cont",
    "n1-imit1-cont2",
    "n1-imit1-cont3",
    "n1-imit-final-c1",
    "n1-imit-final-c1-lr1e5",
]
runs = Path("runs/s13")
stage = Path("runs/ship/boxes-n1")
stage.mkdir(parents=True, exist_ok=True)
shutil.copyfile(runs / chain[-1] / "checkpoint.ckpt", stage / "checkpoint.ckpt")
shutil.copyfile(runs / chain[-1] / "config.json", stage / "config.json")
rows, header = [], None
for i, r in enumerate(chain):
    with open(runs / r / "learning_curve.csv") as f:
        reader = list(csv.reader(f))
    header = header or reader[0]
    body = reader[1:] if i == 0 else reader[2:]  # a resumed run's first row is its start
    rows += [row + [""] * (len(header) - len(row)) for row in body]
with open(stage / "learning_curve.csv", "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(header)
    w.writerows(rows)
cmd = (
    "deepig train --task boxes --robots 1 --threads 2 --units 8 --eval-interval 60 "
    "--eval-episodes 200 --checkpoint-minutes 5 --imitation-coef 1 --agent-steps 10000000 "
    "--out runs/s13/n1-imit1-scratch (tuned preset, the oracle as teacher, seed 0); then "
    "--resume of each run's full checkpoint (Adam and counters go on) with --imitation-coef 1: "
    "runs/s13/n1-imit1-cont, n1-imit1-cont2, n1-imit1-cont3 at lr 1e-4 (to 41.9M agent-steps), "
    "n1-imit-final-c1 with --lr 3e-5 --agent-steps 6000000, n1-imit-final-c1-lr1e5 with "
    "--lr 1e-5 --agent-steps 6000000 (runs/s13/imit.sh, queueD.sh, queueE.sh, queueG.sh; "
    "RESULTS.md sections 24-25)"
)
publish("boxes-n1", Path("runs/ship"), cmd)
meta = {r: deepig.Policy.load(runs / r / "checkpoint.ckpt").metadata for r in chain}


def span(a: str | None, b: str) -> dict[str, float]:
    """Agent-steps and wall seconds from run a's checkpoint (None: from 0) to run b's."""
    return {
        "agent_steps": int(meta[b]["env_steps"]) - (int(meta[a]["env_steps"]) if a else 0),
        "wall_seconds": float(meta[b]["wall_seconds"])
        - (float(meta[a]["wall_seconds"]) if a else 0.0),
    }


stages = [
    {
        "what": "from scratch, tuned preset, lr 1e-4, the oracle as teacher (imitation_coef 1)",
        **span(None, chain[0]),
    },
    {
        "what": "continued with the teacher at lr 1e-4 (full checkpoints: Adam kept), three runs",
        **span(chain[0], chain[3]),
    },
    {"what": "continued with the teacher at lr 3e-5", **span(chain[3], chain[4])},
    {"what": "continued with the teacher at lr 1e-5", **span(chain[4], chain[5])},
]
path = Path("python/deepig/agents/boxes-n1.json")
record = json.loads(path.read_text())
record["stages"] = stages
path.write_text(json.dumps(record, indent=2) + "\n")
print(json.dumps(stages, indent=1))
