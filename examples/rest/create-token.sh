#!/usr/bin/env bash
# Usage: create-token.sh NAME ROLE   (ROLE: viewer, planner, operator or admin)
# Prints the new token's JSON; its "token" field is the secret, shown only this once.
source "$(dirname "$0")/common.sh"
[ $# -eq 2 ] || { echo "usage: $0 NAME ROLE" >&2; exit 2; }
api -H 'Content-Type: application/json' \
    -d "{\"name\": \"$1\", \"role\": \"$2\"}" "$CRANIO_URL/api/v1/tokens"
