#!/usr/bin/env bash
# Create (or refresh) the project-local virtual environment .venv with the pinned
# dependencies of requirements.txt and the three ament_python packages in editable mode.
# Idempotent: does nothing when requirements.txt and the package manifests are unchanged.
# Source it (". scripts/setup_env.sh") to get the venv activated with ROS variables set.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
PY="${PYTHON:-python3}"
stamp_input() { cat "$ROOT/requirements.txt" "$ROOT"/*/setup.py "$ROOT"/*/package.xml; }
STAMP="$(stamp_input | sha256sum | cut -d' ' -f1)"
if [ ! -f "$VENV/.swarm_irl_stamp" ] || [ "$(cat "$VENV/.swarm_irl_stamp")" != "$STAMP" ]; then
    echo "[setup] creating/updating $VENV" >&2
    [ -x "$VENV/bin/python" ] || "$PY" -m venv "$VENV"
    "$VENV/bin/python" -m pip install --quiet --upgrade pip >&2
    "$VENV/bin/python" -m pip install --quiet -r "$ROOT/requirements.txt" >&2
    "$VENV/bin/python" -m pip install --quiet --no-deps \
        -e "$ROOT/epuck_sim" -e "$ROOT/policy_node" -e "$ROOT/irl_trainer" >&2
    echo "$STAMP" > "$VENV/.swarm_irl_stamp"
fi
# shellcheck disable=SC1091
set +u; . "$VENV/bin/activate"; set -u
# The pip-installed ROS 2 leaves AMENT_PREFIX_PATH unset; point it at the venv.
export AMENT_PREFIX_PATH="${AMENT_PREFIX_PATH:-$VENV}"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
export MPLBACKEND="${MPLBACKEND:-Agg}"
