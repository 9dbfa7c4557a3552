"""Ships the eighteenth session's planner-taught network as boxes-n1 (RESULTS.md section 29).

    python tools/ship_posterior_lineage.py

A record of how the shipped ``boxes-n1`` was made from the one before it: two runs
under runs/s18/ (gitignored), the first resumed from the shipped checkpoint (policy only:
its counters start at 0, so the earlier agent's steps come on top), the second from the
first's full checkpoint. The learning curves of the earlier agent and of the two runs
are joined (the later runs' steps and seconds offset by the earlier agent's; a resumed
run's first row, the start's evaluation, dropped), published with
tools/publish_pretrained.py, and the stages added to boxes-n1.json.
"""

from __future__ import annotations

import csv
import json
import shutil
import sys
from pathlib import Path

sys.path.insert(0, "tools")
import deepig
from publish_pretrained import AGENTS_DIR, publish

runs = Path("runs/s18")
chain = ["ft-posterior", "ft-value100"]
before = json.loads((AGENTS_DIR / "boxes-n1.json").read_text())
stage = Path("runs/ship/boxes-n1")
stage.mkdir(parents=True, exist_ok=True)
shutil.copyfile(runs / chain[-1] / "checkpoint.ckpt", stage / "checkpoint.ckpt")
shutil.copyfile(runs / chain[-1] / "config.json", stage / "config.json")
(stage / "warm_start.txt").write_text("boxes-n1\n")
with open(AGENTS_DIR / "boxes-n1_curve.csv") as f:
    reader = list(csv.reader(f))
header, rows = reader[0], reader[1:]
steps0, wall0 = int(before["env_steps"]), float(before["wall_seconds"])
i_steps, i_wall = header.index("env_steps"), header.index("wall_seconds")
for r in chain:
    with open(runs / r / "learning_curve.csv") as f:
        body = list(csv.reader(f))[2:]  # each run resumed: its first row is its start
    for row in body:
        row = row + [""] * (len(header) - len(row))
        row[i_steps] = str(int(row[i_steps]) + steps0)
        row[i_wall] = f"{float(row[i_wall]) + wall0:.3f}"
        rows.append(row)
with open(stage / "learning_curve.csv", "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(header)
    w.writerows(rows)
cmd = (
    before["command"] + "; then, from that agent (the boxes-n1 shipped before, policy only), "
    "deepig train --task boxes --robots 1 --resume python/deepig/agents/boxes-n1.ckpt "
    "--imitation-coef 1 --imitation-teacher posterior --lr 5e-5 --threads 2 --units 8 --seed 0 "
    "--eval-interval 60 --eval-episodes 200 --out runs/s18/ft-posterior (stopped at 11.2M "
    "agent-steps), and --resume of its full checkpoint with --teacher-value-coef 100 added "
    "--out runs/s18/ft-value100 (stopped at 39.5M; runs/s18/ft.sh, ftv.sh; RESULTS.md section 29)"
)
publish("boxes-n1", Path("runs/ship"), cmd)
meta = {r: deepig.Policy.load(runs / r / "checkpoint.ckpt").metadata for r in chain}
stages = before["stages"] + [
    {
        "what": "continued with the posterior planner as teacher (imitation_coef 1) at lr 5e-5",
        "agent_steps": int(meta[chain[0]]["env_steps"]),
        "wall_seconds": float(meta[chain[0]]["wall_seconds"]),
    },
    {
        "what": "continued with its move values too (teacher_value_coef 100), lr 5e-5",
        "agent_steps": int(meta[chain[1]]["env_steps"]) - int(meta[chain[0]]["env_steps"]),
        "wall_seconds": float(meta[chain[1]]["wall_seconds"])
        - float(meta[chain[0]]["wall_seconds"]),
    },
]
path = AGENTS_DIR / "boxes-n1.json"
record = json.loads(path.read_text())
record["stages"] = stages
path.write_text(json.dumps(record, indent=2) + "\n")
print(json.dumps(stages, indent=1))
