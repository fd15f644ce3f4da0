"""bench/bench_resume.py runs and shows what docs/ppo.md "Exact resume" rests on (not a timing test):
a pymunk space cannot be restored mid-episode from body states or pymunk's own copy, the env
snapshot can, and the environments' part of a checkpoint is the size the docs give."""
import json
import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "bench" / "bench_resume.py"


def test_bench_resume_physics_and_cost():
    out = subprocess.run([sys.executable, str(BENCH), "--repeats", "2"], capture_output=True, text=True, timeout=180)
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    physics = report["physics_restore"]
    assert physics["body_rows_rebuild"]["rows_equal_after_restore"]
    # if a pymunk upgrade makes these None, saving the space itself becomes possible: see docs/ppo.md
    assert physics["body_rows_rebuild"]["first_differing_step"] is not None
    assert physics["pymunk_deepcopy"]["first_differing_step"] is not None
    assert physics["env_snapshot"]["first_differing_step"] is None
    cost = report["checkpoint_cost"]
    assert cost["replayed_steps"] == 799 and cost["robots"] == 20
    assert 799 * 20 * 2 * 8 < cost["extra_bytes"] < 799 * 20 * 2 * 8 + 4096
