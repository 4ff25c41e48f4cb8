#!/usr/bin/env bash
# Usage: audit.sh [LIMIT]   the newest audit entries (admin token).
source "$(dirname "$0")/common.sh"
api "$CRANIO_URL/api/v1/audit?limit=${1:-20}"
