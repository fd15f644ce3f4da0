"""launch_graph.py as a user runs it: it starts the graph, and Ctrl-C (SIGINT) stops every node."""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time

from ros_graph_helpers import REPO


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_ctrl_c_stops_the_whole_graph_cleanly(tmp_path) -> None:
    cmd = [sys.executable, str(REPO / "ros_ws" / "scripts" / "launch_graph.py"), "--task", "navigation",
           "--num-robots", "2", "--mode", "realtime", "--log-dir", str(tmp_path / "logs"),
           "--actor", "", "--record", str(tmp_path / "bag")]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    try:
        end = time.monotonic() + 90
        while not any("discovery complete" in x for x in lines):
            line = proc.stdout.readline()
            assert line or proc.poll() is None, "launcher exited early:\n" + "".join(lines)
            lines.append(line)
            assert time.monotonic() < end, "no discovery within 90 s:\n" + "".join(lines)
        pids = [int(m.group(1)) for x in lines for m in [re.search(r"started \S+ \(pid (\d+)\)", x)] if m]
        assert len(pids) == 4                                   # sim, 2 policies, recorder
        assert all(_alive(p) for p in pids)
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=40)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    text = "".join(lines) + out
    assert proc.returncode == 0, text
    assert "stopped by SIGINT" in text and "needed SIG" not in text      # no escalation
    assert not any(_alive(p) for p in pids)
    assert (tmp_path / "bag" / "metadata.yaml").is_file()
