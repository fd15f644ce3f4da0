"""A task from an installed package (entry point group swarm_irl.tasks) reaches the commands
without a line of ours changed; a broken entry point is named and skipped."""
import os
import subprocess
import sys
from pathlib import Path

PLUGIN = '''
from epuck_sim.tasks.navigation import Navigation


class Homing(Navigation):
    """Navigation under another name and success level: a task from outside the project."""

    name = "homing"
    success_threshold = 0.5


HOMING = Homing()
'''


def install_plugin(site: Path, entry_points: str) -> None:
    """A package as pip leaves it: the module and its dist-info with the entry points."""
    (site / "my_homing.py").write_text(PLUGIN)
    info = site / "my_homing-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: my-homing\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[swarm_irl.tasks]\n" + entry_points)


def run(site: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": str(site)})


def test_an_installed_task_is_a_choice_of_the_commands(tmp_path: Path) -> None:
    install_plugin(tmp_path, "homing = my_homing:HOMING\n")
    proc = run(tmp_path, "-m", "policy_node.evaluate", "--policy", "scripted", "--task", "homing",
               "--episodes", "1", "--seed", "3")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "fraction_in_goal_at_end" in proc.stdout + proc.stderr


def test_a_broken_entry_point_is_named_and_the_rest_still_work(tmp_path: Path) -> None:
    install_plugin(tmp_path, "homing = my_homing:HOMING\nbroken = my_homing:MISSING\n"
                             "clash = epuck_sim.tasks:SEARCHING\n")
    proc = run(tmp_path, "-c", "from epuck_sim.tasks import task_names; print(task_names())")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "('searching', 'navigation', 'foraging', 'homing')"
    assert "task entry point 'broken' (my_homing:MISSING) skipped: AttributeError" in proc.stderr
    assert "task entry point 'clash' (epuck_sim.tasks:SEARCHING) skipped: ValueError" in proc.stderr
