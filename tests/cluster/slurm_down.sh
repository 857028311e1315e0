#!/usr/bin/env bash
# Stop the test Slurm that slurm_up.sh started in DIR: cancel its jobs, then stop its daemons by
# the PIDs recorded in DIR/run/pids. DIR is kept (logs in DIR/log).
set -euo pipefail
[[ $# -eq 1 ]] || { echo "usage: $0 DIR" >&2; exit 2; }
# shellcheck source=tests/cluster/slurm_lib.sh
source "$(dirname "$0")/slurm_lib.sh"
slurm_down "$1"
