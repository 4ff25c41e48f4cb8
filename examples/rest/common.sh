# Sourced by the example scripts: where craniod is and which token to use.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
CRANIO_URL=${CRANIO_URL:-http://127.0.0.1:8080}
if [ -z "${CRANIO_TOKEN:-}" ] && [ -f "$here/../../.cranio-demo/admin-token" ]; then
  CRANIO_TOKEN=$(cat "$here/../../.cranio-demo/admin-token")
fi
CRANIO_TOKEN=${CRANIO_TOKEN:-}
# curl that fails on HTTP errors but still prints the JSON error envelope.
api() { curl -sS --fail-with-body -H "Authorization: Bearer $CRANIO_TOKEN" "$@"; echo; }
