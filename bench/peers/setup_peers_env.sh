#!/usr/bin/env bash
# Build (or refresh) bench/peers/.venv: the peer methods' environment (imitation's GAIL and
# AIRL, Stable-Baselines3 PPO) from bench/peers/requirements.txt, plus the three project
# packages installed editable with --no-deps, so the peers use the project's simulator, bag
# loader, metrics and evaluation while their own pins (gymnasium 0.29, SB3 2.2.1, numpy 1.26)
# never touch the product's .venv.
# Idempotent: does nothing when requirements.txt and the package manifests are unchanged.
# PYTHON picks the interpreter (default python3); PEERS_VENV the target folder.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
venv="${PEERS_VENV:-$here/.venv}"
py="${PYTHON:-python3}"
stamp="$(cat "$here/requirements.txt" "$root"/*/setup.py | sha256sum | cut -d' ' -f1)"
# One builder at a time: a second caller (scripts/test.sh starts the build in the background,
# the peers test asks for it again) waits here, then finds the stamp and does nothing.
mkdir -p "$(dirname "$venv")"
exec 9>"$venv.lock"
if ! flock -n 9; then
    echo "[peers-setup] waiting for another build of $venv" >&2
    flock 9
fi
if [ -f "$venv/.peers_stamp" ] && [ "$(cat "$venv/.peers_stamp")" = "$stamp" ]; then
    exit 0
fi
echo "[peers-setup] creating/updating $venv" >&2
start=$(date +%s)
[ -x "$venv/bin/python" ] || "$py" -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --upgrade pip >&2
# torch first and pinned: the resolver then keeps the local CPU build.
"$venv/bin/python" -m pip install --quiet "torch==2.13.0" >&2
"$venv/bin/python" -m pip install --quiet -r "$here/requirements.txt" >&2
"$venv/bin/python" -m pip install --quiet --no-deps \
    -e "$root/epuck_sim" -e "$root/policy_node" -e "$root/irl_trainer" >&2
"$venv/bin/python" -m pip check >&2 || { echo "[peers-setup] pip check reports conflicts (above)" >&2; exit 1; }
echo "$stamp" > "$venv/.peers_stamp"
echo "[peers-setup] done in $(( $(date +%s) - start )) s" >&2
