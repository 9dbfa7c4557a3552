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
  [boxes-n2]="--task boxes --robots 2 --agent-steps 30000000 --preset tuned"
  [boxes-n1-gp]="--task boxes --robots 1 --estimator gp --agent-steps 1500000 --preset tuned"
  [gaussian-n1-gp]="--task gaussian --robots 1 --estimator gp --agent-steps 1500000 --preset tuned"
  [boxes-n3]="--task boxes --robots 3 --agent-steps 5000000 --preset tuned"
  [boxes-n4]="--task boxes --robots 4 --agent-steps 10000000 --preset tuned"
  [terrain-n1]="--task terrain --robots 1 --agent-steps 6000000 --preset tuned"
)
# boxes-n1 is the tuned preset's agent (RESULTS.md, "Learning study": the run of
# benchmarks/time_to_quality.py, then 9.1M agent-steps more with --lr 3e-5 resumed from
# that run's network, section 5; NAME.json lists both stages) and gaussian-n1 the tuned
# preset's 30-minute run (2026-12-18). Every other agent (2026-12-18, third session)
# starts from one of those two shipped networks (SHIPPED_WARM below), and boxes-n3 / n4
# from the boxes-n2 run (WARM: its network and optimiser, its steps included). From
# scratch at N = 2, 2M agent-steps had given a policy worse than a random walk (paper
# preset, RESULTS.md). The runs' exact commands are in each agent's NAME.json (they used
# --eval-interval 60).
# boxes-n2 (fourth session): the shipped one ran its 30M agent-steps in three calls (10M,
# then +5M and +15M resumed from the full checkpoint; RESULTS.md, "Learning study",
# section 8); boxes-n3 / n4 (fifth session) continue its 30M-step checkpoint for 5M /
# 10M agent-steps at N = 3 / 4 (n4 in two calls of 5M; RESULTS.md, section 9).
declare -A WARM=([boxes-n3]=boxes-n2 [boxes-n4]=boxes-n2)
# Agents that start from a *shipped* agent's network (python/deepig/agents/NAME.ckpt,
# policy only: Adam restarts from zero moments and the counters from 0, so the budget is
# this run's alone). terrain-n1 (2026-12-18): the tuned boxes-n1, then 6M agent-steps on
# terrain windows.
declare -A SHIPPED_WARM=([terrain-n1]=boxes-n1 [boxes-n2]=boxes-n1 [boxes-n1-gp]=boxes-n1
  [gaussian-n1-gp]=gaussian-n1)
ORDER=(boxes-n1 gaussian-n1 terrain-n1 boxes-n1-gp gaussian-n1-gp boxes-n2 boxes-n3 boxes-n4)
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
  total=${args##*--agent-steps }
  warm=${WARM[$name]:-}
  if [ -n "$warm" ]; then
    total=$((total + $(steps_of "$OUT/$warm/checkpoint.ckpt")))
  fi
  if [ -f "$dir/checkpoint.ckpt" ]; then
    # --agent-steps is the budget of one call: resume with what is left of the total.
    done_steps=$(steps_of "$dir/checkpoint.ckpt")
    args="${args% --agent-steps *} --agent-steps $((total > done_steps ? total - done_steps : 1))"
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
