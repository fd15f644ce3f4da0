#!/usr/bin/env bash
# Record the expert demonstrations shipped in recordings/demos/: for each task, 10 episodes of
# 5 robots through the live graph in lockstep mode (sim_node, 5 policy_node processes, the
# recorder) with the PPO experts of recordings/experts/<task>/actor.safetensors and
# deterministic actions. Each episode is its own rosbag2 directory
# recordings/demos/<task>_expert/seed_<s> (seeds 0..9), so that every bag stays small (~1.5 MB);
# load them together with irl_trainer's load_bags. Recorded topics: what the IRL loader reads
# plus commands and rewards (ls0..ls7, pose, task_flag, cmd_vel, reward, /arena/description,
# /arena/episode, and the task's own topics such as foraging's carrying); odom and the /arena
# markers are left out to save space.
#   bash scripts/run_record_demos.sh [searching] [navigation] [foraging]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
. "$ROOT/scripts/setup_env.sh"
TASKS=("$@"); [ ${#TASKS[@]} -gt 0 ] || TASKS=(searching navigation)
EPISODES="${EPISODES:-10}"; ROBOTS="${ROBOTS:-5}"; FIRST_SEED="${FIRST_SEED:-0}"
for task in "${TASKS[@]}"; do
    actor="$ROOT/recordings/experts/$task/actor.safetensors"
    [ -f "$actor" ] || { echo "run_record_demos.sh: no expert at $actor" >&2; exit 1; }
    dir="$ROOT/recordings/demos/${task}_expert"
    topics="/arena/description,/arena/episode"
    # the task's own per-robot topics beyond the lights and the pose (foraging: carrying)
    extra="$(python -c "import sys; from epuck_sim.tasks import get_task
print(' '.join(k for k in get_task(sys.argv[1]).topics if k not in ('ls', 'pose')))" "$task")"
    for ((i = 0; i < ROBOTS; i++)); do
        for kind in ls0 ls1 ls2 ls3 ls4 ls5 ls6 ls7 pose task_flag cmd_vel reward $extra; do
            topics="$topics,/epuck_$i/$kind"
        done
    done
    for ((e = 0; e < EPISODES; e++)); do
        seed=$((FIRST_SEED + e))
        out="$dir/seed_$seed"
        [ ! -e "$out" ] || { echo "run_record_demos.sh: $out exists; move it away first" >&2; exit 1; }
        mkdir -p "$dir"
        python "$ROOT/ros_ws/scripts/launch_graph.py" --task "$task" --num-robots "$ROBOTS" --mode lockstep \
            --seed "$seed" --episodes 1 --actor "$actor" --record "$out" --record-topics "$topics"
    done
done
