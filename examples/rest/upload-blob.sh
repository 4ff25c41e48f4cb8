#!/usr/bin/env bash
# Usage: upload-blob.sh FILE [MEDIA_TYPE]   stores FILE; prints its hash and size.
source "$(dirname "$0")/common.sh"
[ $# -ge 1 ] || { echo "usage: $0 FILE [MEDIA_TYPE]" >&2; exit 2; }
api -H "Content-Type: ${2:-application/octet-stream}" --data-binary "@$1" "$CRANIO_URL/api/v1/blobs"
