#!/usr/bin/env bash
# Loaded and refused plugins (a refused one has a code and a reason).
source "$(dirname "$0")/common.sh"
api "$CRANIO_URL/api/v1/plugins${1:+?kind=$1}"
