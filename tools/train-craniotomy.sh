#!/usr/bin/env bash
# Reproduces the shipped craniotomy model (models/cma-craniotomy.cpm) from seeds alone:
#   tools/train-craniotomy.sh [OUT_DIR]        (after ./cranio setup; ≈ 15 min of data and
#                                               ≈ 60 min of training on 2 cores, ~6 GB of disk)
# Data: the 100 plate trials of the perception recipe (seeds 1000–1099), 28 open-loop phantom
# spirals (R 4–6 mm, varied: seeds 2000–2013, 2100–2113), and — since 2026-12-18 — 40 open-loop
# craniotomies on ten anatomical skulls that no evaluation uses (skull seeds 101–110, trial
# seeds 610000–610039, R 4–10 mm, the standard perturbations, the workshop's saw in 30 % of
# them): the T_main an executor meets on real anatomy is exactly an open loop's until its first
# call. Each folder splits 80/20 for validation (early stopping and the ABF's tuning).
# Then `cp OUT_DIR/cma-craniotomy.cpm models/` ships it.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${BUILD_DIR:-build}
out=${1:-craniotomy-run}
noise=../shared/data/sounds/circular_saw.wav
mkdir -p "$out"
[ -d "$out/plates" ] || "$build/tools/cranio-sim" plates --count 100 --seed 1000 --out "$out/plates" 2>/dev/null
[ -d "$out/spirals-a" ] || "$build/tools/cranio-sim" spirals --count 14 --seed 2000 --radius 4 --vary --out "$out/spirals-a" 2>/dev/null
[ -d "$out/spirals-b" ] || "$build/tools/cranio-sim" spirals --count 14 --seed 2100 --radius 4 --vary --out "$out/spirals-b" 2>/dev/null
[ -d "$out/anatomical" ] || "$build/tools/cranio-experiment" --executors open_loop --trials 40 \
  --seed 610000 --skull anatomical --skulls 10 --skull-seed 101 --radius-min 4 --radius-max 10 \
  --background "$noise" --record "$out/anatomical" --out "$out/anatomical.json" >/dev/null 2>&1
OMP_NUM_THREADS=1 "$build/tools/cranio-train" --data "$out/plates" --data "$out/spirals-a" \
  --data "$out/spirals-b" --data "$out/anatomical" --out "$out/cma-craniotomy.cpm" --stride 20 \
  --dense-near-onset 0.5 --keep-after-breakthrough 1.0 --epochs 12 --patience 3 \
  --max-batches 250 --seed 1 --check-seeds 9500:3 2>"$out/train.log"
echo "model: $out/cma-craniotomy.cpm"
