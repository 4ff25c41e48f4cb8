#!/usr/bin/env bash
# Perception trained in its own loop (DAgger, issue #14): the projection executor runs with the
# current network on randomized closed-loop craniotomies (phantoms and anatomical skulls, room
# noise in 30 % of them); every cycle is labelled from the simulator's local truth (4 only where
# the tip is through: the per-arc signal completion by sensing uses); the network is retrained,
# warm-started, on the plates plus every round so far; repeat.
#
#   tools/dagger.sh [OUT_DIR] [ROUNDS] [TRIALS]     (after ./cranio setup; defaults 3 and 16;
#                                                    ≈ 15 min a round on 2 cores)
#
# Round r's experiment (seeds 600000 + 1000 r …) runs with round r−1's model, so its tables are
# that model's closed-loop figures, per regime (approach, T_main, search passes, T_mod,
# completion passes). The held-out check of the last model is docs/perception.md's command.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${BUILD_DIR:-build}
out=${1:-dagger-run}
rounds=${2:-3}
trials=${3:-16}
noise=${NOISE_WAV:-../shared/data/sounds/circular_saw.wav}
model=${INIT_MODEL:-models/cma-craniotomy.cpm}
exp=${EXPERIMENT:-$build/tools/cranio-experiment}  # e.g. a -march=native build for speed
mkdir -p "$out"
[ -d "$out/plates" ] || "$build/tools/cranio-sim" plates --count 100 --seed 1000 --out "$out/plates" 2>/dev/null
data=(--data "$out/plates")
for r in $(seq 1 "$rounds"); do
  d="$out/round-$r"
  seed=$((600000 + 1000 * r))
  common=(--executors projection --perception "$model" --sensed-completion --local-labels
    --background "$noise" --radius-min 4 --radius-max 10 --extra-depth 2.5)
  [ -f "$d/phantom.json" ] || "$exp" "${common[@]}" --trials "$trials" --seed "$seed" \
    --record "$d/phantom" --out "$d/phantom.json" >"$d-phantom.md" 2>/dev/null
  [ -f "$d/anatomical.json" ] || "$exp" "${common[@]}" --trials $((trials / 2)) \
    --seed $((seed + 500)) --skull anatomical --skulls 4 \
    --record "$d/anatomical" --out "$d/anatomical.json" >"$d-anatomical.md" 2>/dev/null
  echo "round $r, model $model:"; cat "$d-phantom.md" "$d-anatomical.md"
  data+=(--data "$d/phantom" --data "$d/anatomical")
  [ -f "$out/model-$r.cpm" ] || OMP_NUM_THREADS=1 "$build/tools/cranio-train" --init "$model" \
    "${data[@]}" --out "$out/model-$r.cpm" --stride 20 --dense-near-onset 0.5 --epochs 4 \
    --patience 2 --max-batches 200 --seed "$r" --check-seeds 9500:3 --quiet 2>"$out/train-$r.log"
  model="$out/model-$r.cpm"
done
echo "last model: $model"
