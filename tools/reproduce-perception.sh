#!/usr/bin/env bash
# Reproduces the shipped perception models and their evaluation table from seeds alone:
#   tools/reproduce-perception.sh [OUT_DIR]        (after ./cranio setup; ≈ 35 min on 2 cores)
# Training: 100 simulated plate trials, seeds 1000–1099 (the last 20 held out for validation,
# early stopping and the ABF tuning). Evaluation: 20 held-out trials, seeds 9000–9019.
# Then `cp OUT_DIR/cma-fused.cpm OUT_DIR/force-threshold.cpm models/` ships them.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${BUILD_DIR:-build}
out=${1:-perception-run}
mkdir -p "$out"
[ -d "$out/train" ] || "$build/tools/cranio-sim" plates --count 100 --seed 1000 --out "$out/train" 2>/dev/null
[ -d "$out/test" ] || "$build/tools/cranio-sim" plates --count 20 --seed 9000 --out "$out/test" 2>/dev/null
train() {
  OMP_NUM_THREADS=1 "$build/tools/cranio-train" --data "$out/train" --out "$out/cma-$1.cpm" \
    --modalities "$1" --stride 2 --epochs 20 --patience 4 --seed 1 --check-seeds 9500:3 --quiet \
    2> "$out/train-$1.log"
}
# One libtorch thread each, two at a time on two cores.
train fused & train force & wait
train sound
"$build/tools/cranio-train" --data "$out/train" --out "$out/force-threshold.cpm" --detector threshold \
  --check-seeds 9500:3
"$build/tools/cranio-eval" --data "$out/test" --model fused="$out/cma-fused.cpm" \
  --model force-only="$out/cma-force.cpm" --model sound-only="$out/cma-sound.cpm" \
  --model force-threshold="$out/force-threshold.cpm" --out "$out/eval"
