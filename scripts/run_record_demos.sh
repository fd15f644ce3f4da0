#!/usr/bin/env bash
# Record the expert demonstrations shipped in recordings/demos/: for each task, 10 episodes of
# 5 robots through the live graph in lockstep mode, with the PPO experts of
# recordings/experts/<task>/actor.safetensors, deterministic actions, seed 0.
# The recorded topics are what the IRL loader reads plus the commands and rewards
# (ls0..ls7, pose, task_flag, cmd_vel, reward, /arena/description, /arena/episode); odom and
# the /arena markers are left out to keep each bag small.
#   bash scripts/run_record_demos.sh [searching] [navigation]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
. "$ROOT/scripts/setup_env.sh"
TASKS=("$@"); [ ${#TASKS[@]} -gt 0 ] || TASKS=(searching navigation)
EPISODES="${EPISODES:-10}"; ROBOTS="${ROBOTS:-5}"; SEED="${SEED:-0}"
for task in "${TASKS[@]}"; do
    actor="$ROOT/recordings/experts/$task/actor.safetensors"
    [ -f "$actor" ] || { echo "run_record_demos.sh: no expert at $actor" >&2; exit 1; }
    out="$ROOT/recordings/demos/${task}_expert"
    [ ! -e "$out" ] || { echo "run_record_demos.sh: $out exists; move it away first" >&2; exit 1; }
    mkdir -p "$(dirname "$out")"
    topics="/arena/description,/arena/episode"
    for ((i = 0; i < ROBOTS; i++)); do
        for kind in ls0 ls1 ls2 ls3 ls4 ls5 ls6 ls7 pose task_flag cmd_vel reward; do
            topics="$topics,/epuck_$i/$kind"
        done
    done
    python "$ROOT/ros_ws/scripts/launch_graph.py" --task "$task" --num-robots "$ROBOTS" --mode lockstep \
        --seed "$SEED" --episodes "$EPISODES" --actor "$actor" --record "$out" \
        --recorder-param "topics:=[$topics]"
done
