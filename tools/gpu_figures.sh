#!/usr/bin/env bash
# The GPU figures of docs/trainer.md "Training on GPUs": env-steps/s of collection and of whole
# iterations on the MuJoCo Warp backend at 4 096 and 16 384 arena copies, for the PD-target
# fighters, the tracker and the commanded fighters. Each run is bounded (STEP_TIMEOUT seconds);
# the whole set takes a few minutes on one GPU after Warp's first kernel compile.
#
#   tools/gpu_figures.sh [DEVICE] [ENVS...]      (defaults: cuda, 4096 16384)
set -u
cd "$(dirname "$0")/.."
PY=.venv/bin/python
DEVICE=${1:-cuda}
shift || true
if [ $# -gt 0 ]; then ENVS=("$@"); else ENVS=(4096 16384); fi
STEP_TIMEOUT=${STEP_TIMEOUT:-240}
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader 2>/dev/null || echo "no nvidia-smi"
for config in shadowbox tracker shadowbox_commanded; do
  for n in "${ENVS[@]}"; do
    echo "== $config, $n copies"
    timeout "$STEP_TIMEOUT" "$PY" trainer/bench.py --backend warp --warp-train --device "$DEVICE" \
      --config "trainer/configs/$config.toml" --warp-envs "$n" --iters 2 || echo "gpu_figures: $config at $n copies failed or timed out (exit $?)"
  done
done
