#!/bin/bash
# Seed corpora for the fuzzers (fuzz/*.cc) in $1/<target>/, from ../shared/data and small
# files written here. Large files are cut to their first 64 KiB: the header is what a parser
# trusts, and libFuzzer mutates small inputs faster. Idempotent.
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
data="$here/../shared/data"
dst="$1"
mkdir -p "$dst"/{fuzz_model_import,fuzz_point_cloud,fuzz_recording,fuzz_fri_codec,fuzz_url,fuzz_json_body}
seed() {  # target name prefix-byte(octal or '') < bytes
  local t="$1" n="$2" p="$3"
  { [ -n "$p" ] && printf "\\$p"; head -c 65536; } >"$dst/$t/$n"
}
# fuzz_model_import: the first byte picks the file name (0 stl, 1 obj, 2 ply, 3 mha, 4 nii, 6 zip).
printf 'solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 30 0 0\nvertex 0 30 0\nendloop\nendfacet\nendsolid s\n' | seed fuzz_model_import stl-ascii 000
printf 'v 0 0 0\nv 30 0 0\nv 0 30 0\nv 0 0 30\nf 1 2 3\nf 1 3 4\nf 1 2 4\nf 2 3 4\n' | seed fuzz_model_import obj 001
printf 'ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n30 0 0\n0 30 0\n3 0 1 2\n' | seed fuzz_model_import ply 002
printf 'ObjectType = Image\nNDims = 3\nDimSize = 4 4 4\nElementType = MET_SHORT\nElementSpacing = 1 1 1\nElementDataFile = LOCAL\n' | { cat; head -c 128 /dev/zero; } | seed fuzz_model_import mha-tiny 003
seed fuzz_model_import mha-head 003 <"$data/ct/headsq.mha"
seed fuzz_model_import obj-skull 001 <"$data/meshes/skull-outer-lowres.obj"
# fuzz_point_cloud
for f in "$data"/pointclouds/*.pcd; do seed fuzz_point_cloud "$(basename "$f")" '' <"$f"; done
printf 'ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 1 1\n' | seed fuzz_point_cloud ply ''
# fuzz_recording: recordings the tests leave behind, when a build tree has them.
find "$here/build" -name '*.crec' -size -1M 2>/dev/null | head -5 | while read -r f; do
  seed fuzz_recording "$(basename "$f")" '' <"$f"
done
printf 'CREC' | seed fuzz_recording magic ''
# fuzz_fri_codec: protobuf-shaped bytes (field 1 varint, field 2 length-delimited).
printf '\x0a\x06\x08\x42\x51\x24\x10\x01' | seed fuzz_fri_codec monitoring ''
printf '\x0a\x05\x08\x01\x40\x03\x10\x01' | seed fuzz_fri_codec command ''
# fuzz_url
for t in '/api/v1/sessions/3/live?rate_hz=50&access_token=cranio_x' '/api/v1/models?name=a%20b.stl&unit=cm' '/%2e%2e/etc' '/a?x=%zz'; do
  printf '%s' "$t" | seed fuzz_url "url$(printf '%s' "$t" | md5sum | cut -c1-8)" ''
done
# fuzz_json_body: bodies of the API's routes (see api/openapi.yaml)
i=0
for b in '{"model_id":1,"center_mm":[0,0,71.3],"use_outer_normal":true,"radius_mm":4,"depth_per_turn_mm":0.5}' \
  '{"name":"a","role":"viewer"}' '{"plan_id":1,"realtime":false,"hardware":"sim","hardware_config":{"ct":{"noise_hu":5}}}' \
  '{"pairs":[{"T_base_flange":[[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]],"T_camera_marker":[[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}]}' \
  '{"model_id":1,"cloud_hash":"ab","unit":"mm","landmarks":[{"model_mm":[1,2,3],"cloud":[4,5,6]}]}'; do
  printf '%s' "$b" | seed fuzz_json_body "body$i" ''
  i=$((i + 1))
done
