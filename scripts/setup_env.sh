#!/usr/bin/env bash
# Create (or refresh) the project-local virtual environment .venv with the pinned
# dependencies of requirements.txt and the three ament_python packages in editable mode.
# Idempotent: does nothing when requirements.txt and the package manifests are unchanged.
#
# Run it (`bash scripts/setup_env.sh`) to install only, or source it
# (`. scripts/setup_env.sh`) to also get the venv activated with the ROS variables set.
# Sourced, it leaves the caller's shell options as they were (the install itself runs in a
# subshell under `set -euo pipefail`), defines no helper names in the caller's shell, and
# returns 1 with a message when the install fails; run as a script it exits non-zero.

# The install, in a subshell: strict mode there never leaks into an interactive shell.
_swarm_irl_install() (
    set -euo pipefail
    root="$1"
    venv="$root/.venv"
    # Physical paths: a tree that links .venv and the packages from elsewhere (a benchmark's
    # snapshot of the scripts) must not write its own temporary path into the entry points.
    [ -d "$venv" ] && venv="$(cd "$venv" && pwd -P)"
    real() { (cd "$root/$1" && pwd -P); }
    py="${PYTHON:-python3}"
    stamp="$(cat "$root/requirements.txt" "$root"/*/setup.py "$root"/*/package.xml | sha256sum | cut -d' ' -f1)"
    if ! { [ -f "$venv/.swarm_irl_stamp" ] && [ "$(cat "$venv/.swarm_irl_stamp")" = "$stamp" ]; }; then
        echo "[setup] creating/updating $venv" >&2
        # Chained: errexit does not apply when the caller tests this function (sourced mode).
        { [ -x "$venv/bin/python" ] || "$py" -m venv "$venv"; } \
            && "$venv/bin/python" -m pip install --quiet --upgrade pip >&2 \
            && "$venv/bin/python" -m pip install --quiet -r "$root/requirements.txt" >&2 \
            && "$venv/bin/python" -m pip install --quiet --no-deps \
                -e "$(real epuck_sim)" -e "$(real policy_node)" -e "$(real irl_trainer)" >&2 \
            && echo "$stamp" > "$venv/.swarm_irl_stamp" \
            || exit 1
    fi
    # tf2_msgs has no wheel: generate and compile it (about 2 s; skipped while its stamp, the
    # script's hash, matches). Without it the simulator cannot publish /tf: warn, do not fail.
    tf_script="$root/scripts/build_tf2_msgs.py"
    tf_stamp="$( [ -f "$tf_script" ] && sha256sum "$tf_script" | cut -d' ' -f1 || true)"
    if [ -n "$tf_stamp" ] && [ "$(cat "$venv/share/tf2_msgs/.swarm_irl_build_stamp" 2>/dev/null)" != "$tf_stamp" ]; then
        "$venv/bin/python" "$tf_script" --venv "$venv" >&2 \
            || echo "[setup] WARNING: tf2_msgs could not be built (above); /tf and /tf_static stay unpublished" >&2
    fi
)

if [ "${BASH_SOURCE[0]}" = "$0" ]; then
    # Executed: install (or fail with its exit code) and stop; activation would die with us.
    set -euo pipefail
    _swarm_irl_install "$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
    exit 0
fi

# Sourced: everything below runs in the caller's shell, under the caller's options.
# `set +o` lists the commands that restore every option, but a command substitution does not
# inherit errexit, so that one is taken from $-.
_swarm_irl_opts="$(set +o)"
case $- in *e*) _swarm_irl_opts="$_swarm_irl_opts
set -e" ;; esac
set +eu
_swarm_irl_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if ! _swarm_irl_install "$_swarm_irl_root"; then
    echo "[setup] FAILED: could not create or update $_swarm_irl_root/.venv (see the messages above)" >&2
    eval "$_swarm_irl_opts"
    unset -f _swarm_irl_install
    unset _swarm_irl_opts _swarm_irl_root
    return 1
fi
# shellcheck disable=SC1091
. "$_swarm_irl_root/.venv/bin/activate"
# The pip-installed ROS 2 leaves AMENT_PREFIX_PATH unset; point it at the venv.
export AMENT_PREFIX_PATH="${AMENT_PREFIX_PATH:-$_swarm_irl_root/.venv}"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
export MPLBACKEND="${MPLBACKEND:-Agg}"
eval "$_swarm_irl_opts"
unset -f _swarm_irl_install
unset _swarm_irl_opts _swarm_irl_root
