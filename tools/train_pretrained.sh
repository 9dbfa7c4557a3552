#!/usr/bin/env bash
# Trains the agents shipped in python/deepig/agents/ (issue 5), one after the other,
# at the lowest CPU priority, into runs/pretrained/<name>/. Re-running skips the agents
# whose run finished and resumes an interrupted one from its checkpoint.
# Budgets are agent-steps (not minutes) so a busy machine slows a run down but does not
# shorten it. Usage: bash tools/train_pretrained.sh [name ...]   (default: all, in order)
set -uo pipefail
cd "$(dirname "$0")/.."
OUT=runs/pretrained
COMMON=(--threads 2 --units 8 --eval-interval 30 --eval-episodes 50 --checkpoint-minutes 3)

declare -A ARGS=(
  [boxes-n1]="--task boxes --robots 1 --minutes 60 --preset tuned"
  [gaussian-n1]="--task gaussian --robots 1 --minutes 30 --preset tuned"
  [boxes-n1-gp]="--task boxes --robots 1 --estimator gp --agent-steps 1500000 --preset tuned"
  [gaussian-n1-gp]="--task gaussian --robots 1 --estimator gp --agent-steps 1500000 --preset tuned"
  [terrain-n1]="--task terrain --robots 1 --agent-steps 6000000 --preset tuned"
  # Stages (not shipped) and the multi-robot agents.
  [boxes-n2-30m]="--task boxes --robots 2 --agent-steps 30000000 --preset tuned"
  [boxes-n2-hi]="--task boxes --robots 2 --agent-steps 15000000 --preset tuned"
  [boxes-n2]="--task boxes --robots 2 --lr 3e-5 --agent-steps 5000000 --preset tuned"
  [boxes-n3-hi]="--task boxes --robots 3 --agent-steps 10000000 --preset tuned"
  [boxes-n3]="--task boxes --robots 3 --lr 3e-5 --agent-steps 5000000 --preset tuned"
  [boxes-n4-hi]="--task boxes --robots 4 --agent-steps 20000000 --preset tuned"
  [boxes-n4-lo1]="--task boxes --robots 4 --lr 3e-5 --agent-steps 5000000 --preset tuned"
  [boxes-n4-hi2]="--task boxes --robots 4 --agent-steps 10000000 --preset tuned"
  [boxes-n4-lo2]="--task boxes --robots 4 --lr 3e-5 --agent-steps 5000000 --preset tuned"
  [boxes-n4]="--task boxes --robots 4 --lr 3e-5 --agent-steps 10000000 --preset tuned --avoidance-coef 5 --avoidance-rule moves"
  [boxes-n4-shield]="--task boxes --robots 4 --lr 3e-5 --agent-steps 5000000 --preset tuned --shield"
)
# boxes-n1 is the tuned preset's agent (RESULTS.md, "Learning study": the run of
# benchmarks/time_to_quality.py, then 9.1M agent-steps more with --lr 3e-5 resumed from
# that run's network, section 5, then 8.8M more with --lr 3e-5 --entropy-coef 0, section
# 12, then (eighth session) 24M more with --lr 3e-5 --gamma 0.98, section 15, resumed from
# the shipped network and then from that run's own checkpoint, then (ninth session) from
# that run's checkpoint 4.9M more at lr 3e-5 and 12M at --lr 1e-5, section 18; NAME.json lists the
# stages and their commands; tools/publish_continuation.py ships such a stage) and gaussian-n1 the tuned
# preset's 30-minute run (2026-12-18). Every other agent (2026-12-18, third session)
# starts from one of those two shipped networks (SHIPPED_WARM below) or continues a run
# beside it (WARM: its network and optimiser, its steps included). From
# scratch at N = 2, 2M agent-steps had given a policy worse than a random walk (paper
# preset, RESULTS.md). The runs' exact commands are in each agent's NAME.json (they used
# --eval-interval 60).
# The multi-robot agents (fourth to sixth sessions; RESULTS.md, "Learning study",
# sections 8, 9 and 11): 30M agent-steps at N = 2 from the shipped boxes-n1 (the stage
# boxes-n2-30m; the shipped runs made it in three calls, 10M + 5M + 15M), then from that
# run's full checkpoint 15M / 10M / 20M more at N = 2 / 3 / 4 with the preset's lr 1e-4
# (the -hi stages; the shipped runs made n3 in two calls of 5M, n4 in three: 5M + 5M + 10M), and last 5M
# agent-steps at lr 3e-5 (the low-lr stage cut the AUC by 2-4 at N = 3 / 4, section 11).
# boxes-n4 then had 10M more at lr 1e-4 and a second 5M at lr 3e-5 (seventh session,
# section 13: -0.96 AUC; the stages boxes-n4-lo1 and boxes-n4-hi2), the stage boxes-n4-lo2
# (the boxes-n4 shipped until the eleventh session), and last 10M at lr 3e-5 with learned
# avoidance (section 21: --avoidance-coef 5 --avoidance-rule moves). The shipped run
# resumed the shipped lo2 network (policy only, fresh Adam moments) and then its own
# full checkpoint; here both boxes-n4 and boxes-n4-shield continue lo2's full checkpoint
# (its Adam moments too), the nearest the script comes to that.
declare -A WARM=([boxes-n2-hi]=boxes-n2-30m [boxes-n2]=boxes-n2-hi [boxes-n3-hi]=boxes-n2-30m
  [boxes-n3]=boxes-n3-hi [boxes-n4-hi]=boxes-n2-30m [boxes-n4-lo1]=boxes-n4-hi
  [boxes-n4-hi2]=boxes-n4-lo1 [boxes-n4-lo2]=boxes-n4-hi2 [boxes-n4]=boxes-n4-lo2
  [boxes-n4-shield]=boxes-n4-lo2)
# Agents that start from a *shipped* agent's network (python/deepig/agents/NAME.ckpt,
# policy only: Adam restarts from zero moments and the counters from 0, so the budget is
# this run's alone). terrain-n1 (2026-12-18): the tuned boxes-n1, then 6M agent-steps on
# terrain windows.
# boxes-n4-shield (eighth session, section 14): the then shipped boxes-n4 (the stage
# boxes-n4-lo2 above) trained 5M agent-steps more through the collision shield.
declare -A SHIPPED_WARM=([terrain-n1]=boxes-n1 [boxes-n2-30m]=boxes-n1 [boxes-n1-gp]=boxes-n1
  [gaussian-n1-gp]=gaussian-n1)
ORDER=(boxes-n1 gaussian-n1 terrain-n1 boxes-n1-gp gaussian-n1-gp boxes-n2-30m boxes-n2-hi boxes-n2
  boxes-n3-hi boxes-n3 boxes-n4-hi boxes-n4-lo1 boxes-n4-hi2 boxes-n4-lo2 boxes-n4 boxes-n4-shield)
[ $# -gt 0 ] && ORDER=("$@")

# One training at a time: wait for any run already going (e.g. an earlier queue's).
while pgrep -f "deepig.cli train" >/dev/null; do sleep 20; done

for name in "${ORDER[@]}"; do
  dir=$OUT/$name
  if [ -f "$dir/DONE" ]; then echo "$name: done already"; continue; fi
  mkdir -p "$OUT"
  args=${ARGS[$name]}
  resume=()
  steps_of() { python -c "import deepig._core as c; print(c.load_checkpoint('$1')['env_steps'])"; }
  total=$(sed -nE 's/.*--agent-steps ([0-9]+).*/\1/p' <<<"$args")
  warm=${WARM[$name]:-}
  if [ -n "$warm" ] && [ ! -f "$OUT/$warm/DONE" ]; then
    echo "$name: needs $warm first (bash tools/train_pretrained.sh $warm $name)"
    continue
  fi
  if [ -n "$warm" ]; then
    total=$((total + $(steps_of "$OUT/$warm/checkpoint.ckpt")))
  fi
  if [ -f "$dir/checkpoint.ckpt" ]; then
    # --agent-steps is the budget of one call: resume with what is left of the total (a
    # --minutes budget starts again in full).
    done_steps=$(steps_of "$dir/checkpoint.ckpt")
    left=$((total > done_steps ? total - done_steps : 1))
    args=$(sed -E "s/--agent-steps [0-9]+/--agent-steps $left/" <<<"$args")
    resume=(--resume "$dir/checkpoint.ckpt")
  elif [ -n "$warm" ]; then
    resume=(--resume "$OUT/$warm/checkpoint.ckpt")
  elif [ -n "${SHIPPED_WARM[$name]:-}" ]; then
    resume=(--resume "python/deepig/agents/${SHIPPED_WARM[$name]}.ckpt")
  fi
  if [ -n "$warm" ]; then mkdir -p "$dir" && echo "$warm" >"$dir/warm_start.txt"; fi
  if [ -n "${SHIPPED_WARM[$name]:-}" ]; then
    mkdir -p "$dir" && echo "${SHIPPED_WARM[$name]}" >"$dir/warm_start.txt"
  fi
  echo "$(date -u +%FT%TZ) $name: training ($args)"
  # shellcheck disable=SC2086
  if nice -n 19 python -m deepig.cli train $args "${COMMON[@]}" --out "$dir" \
      "${resume[@]}" >"$dir.log" 2>&1; then
    touch "$dir/DONE"
    echo "$(date -u +%FT%TZ) $name: finished"
  else
    echo "$(date -u +%FT%TZ) $name: FAILED (see $dir.log)"
  fi
done
