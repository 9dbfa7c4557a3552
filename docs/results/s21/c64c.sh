#!/bin/bash
# The shipped boxes-n1 widened to 64 filters per convolution (tools/widen_network.py,
# outputs unchanged), on with its recipe: posterior teacher (64 fields), CE 1 + move
# values 100, lr 5e-5 (RESULTS section 32); resumed from runs/s21/c64b (after runs/s21/c64) with the GEMM kernels' uniform-window reuse.
cd /work/main
exec nice deepig train --task boxes --robots 1 --resume runs/s21/c64b/checkpoint.ckpt \
  --imitation-coef 1 --imitation-teacher posterior --teacher-value-coef 100 \
  --lr 5e-5 --agent-steps 64000000 --threads 2 --units 8 --seed 0 --eval-interval 300 \
  --eval-episodes 200 --checkpoint-minutes 3 --out runs/s21/c64c "$@"
