"""colcon builds ros_ws/ into an overlay whose node executables run from install/<pkg>/lib/<pkg>/.

The build goes to a temporary build/install base so ros_ws/install is left alone. The test
then starts sim_node from the install tree (the path `ros2 run epuck_sim sim_node` runs),
sees its topics on the graph, stops it with SIGINT, and checks that a policy_node from the
install tree rejects a bad parameter with a message naming it.
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ros_graph_helpers import REPO
from graph_tools import Expectation, GraphProbe

EXECUTABLES = {"epuck_sim": ["sim_node"], "policy_node": ["policy_node"],
               "irl_trainer": ["recorder_node", "trainer_node"]}


@pytest.fixture(scope="module")
def install_base(tmp_path_factory: pytest.TempPathFactory) -> Path:
    colcon = Path(sys.executable).parent / "colcon"
    if not colcon.is_file():
        colcon = Path(shutil.which("colcon") or "colcon")
    base = tmp_path_factory.mktemp("colcon")
    env = dict(os.environ, AMENT_PREFIX_PATH=os.environ.get("AMENT_PREFIX_PATH", sys.prefix))
    proc = subprocess.run(
        [str(colcon), "--log-base", str(base / "log"), "build", "--base-paths", str(REPO / "ros_ws" / "src"),
         "--build-base", str(base / "build"), "--install-base", str(base / "install"),
         "--event-handlers", "console_direct-"],
        cwd=base, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, f"colcon build failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return base / "install"


def test_every_node_is_an_executable_where_ros2_run_looks(install_base: Path) -> None:
    for pkg, exes in EXECUTABLES.items():
        for exe in exes:
            path = install_base / pkg / "lib" / pkg / exe
            assert path.is_file() and os.access(path, os.X_OK), f"{path} missing or not executable"
        assert (install_base / pkg / "share" / "ament_index" / "resource_index" / "packages" / pkg).is_file()


def test_sim_node_runs_from_the_install_tree(install_base: Path) -> None:
    exe = install_base / "epuck_sim" / "lib" / "epuck_sim" / "sim_node"
    proc = subprocess.Popen([str(exe), "--ros-args", "-p", "mode:=realtime", "-p", "num_robots:=2",
                             "-p", "task:=navigation"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            start_new_session=True)
    try:
        exp = Expectation()
        for t in ("/epuck_0/ls0", "/epuck_1/pose", "/epuck_1/task_flag", "/clock", "/arena"):
            exp.need_publishers(t, 1)
        exp.need_subscribers("/epuck_1/cmd_vel", 1)
        with GraphProbe("colcon_probe") as probe:
            probe.wait_for(exp, timeout=60.0, alive=lambda: "" if proc.poll() is None else
                           f"sim_node exited with {proc.returncode}")
        os.kill(proc.pid, signal.SIGINT)
        out, _ = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, out.decode()[-2000:]        # stopped by SIGINT
    assert b"realtime navigation, 2 robots" in out


def test_policy_node_from_the_install_tree_names_a_bad_parameter(install_base: Path) -> None:
    exe = install_base / "policy_node" / "lib" / "policy_node" / "policy_node"
    start = time.monotonic()
    proc = subprocess.run([str(exe), "--ros-args", "-p", "task:=juggling"], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert "parameter 'task' must be one of" in proc.stderr and "juggling" in proc.stderr
    assert time.monotonic() - start < 120
