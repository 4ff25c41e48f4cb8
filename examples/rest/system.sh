#!/usr/bin/env bash
# Server identity and health: public, for dashboards and monitoring.
source "$(dirname "$0")/common.sh"
curl -sS --fail-with-body "$CRANIO_URL/api/v1/system"; echo
curl -sS --fail-with-body "$CRANIO_URL/api/v1/health"; echo
