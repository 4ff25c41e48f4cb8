#!/usr/bin/env bash
# Installs this build into a temporary prefix, builds examples/plugin-template against it with
# find_package(Cranio) as a plugin author would, and checks the result loads like in craniod.
set -euo pipefail
build_dir=$1 template_dir=$2 checker=$3 contract_tests=$4
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cmake --install "$build_dir" --prefix "$work/prefix" >/dev/null
cmake -S "$template_dir" -B "$work/build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$work/prefix" >/dev/null
cmake --build "$work/build" >/dev/null
out=$("$checker" check "$work/build/mesh_stats.so")
echo "$out"
grep -q '"name": "example-mesh-stats"' <<<"$out"
# The same contract suite the in-tree plugins pass.
CRANIO_CONTRACT_PLUGINS="$work/build/mesh_stats.so" "$contract_tests" \
  --gtest_filter='EveryPlugin/PluginContract.*/mesh_stats' --gtest_brief=1
