#!/usr/bin/env bash
# The main job on the embedded default (installs what it needs into .venv first).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
. "$ROOT/scripts/setup_env.sh"
cd "$ROOT"
exec swarm-irl reproduce "$@"
