#!/usr/bin/env bash
# Start the single-node test Slurm (tests/cluster/slurm_lib.sh) in DIR (default: a new temp dir)
# and leave it running; prints the line to paste: export SLURM_CONF=…  Stop it with
# tests/cluster/slurm_down.sh DIR.
set -euo pipefail
# shellcheck source=tests/cluster/slurm_lib.sh
source "$(dirname "$0")/slurm_lib.sh"
slurm_up "${1:-}" || { rc=$?; slurm_down; exit "$rc"; }
echo "export SLURM_CONF=$SLURM_CONF   # stop: $(dirname "$0")/slurm_down.sh $SLURM_TEST_DIR"
