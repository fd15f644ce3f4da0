"""scripts/build_tf2_msgs.py: the venv holds the tf2_msgs it built from the current script,
a second run does nothing, a foreign tf2_msgs is left alone and a venv without the ROS
interfaces fails with a message naming what is missing. (That the built type works on the
graph and in rosbags is tests/ros/test_ps_tf.py's job.)"""
from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "build_tf2_msgs.py"


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True, timeout=300,
                          env={k: v for k, v in os.environ.items() if k != "_ROS_WHEELS_BOOTSTRAP_COMPLETE"})


def _site(venv: Path) -> Path:
    return venv / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "site-packages"


def test_the_venv_holds_this_scripts_build_and_a_rerun_does_nothing() -> None:
    venv = Path(sys.prefix)
    stamp = venv / "share" / "tf2_msgs" / ".swarm_irl_build_stamp"
    assert stamp.read_text() == hashlib.sha256(SCRIPT.read_bytes()).hexdigest(), \
        "the venv's tf2_msgs was not built by the current script (run scripts/setup_env.sh)"
    assert (_site(venv) / "tf2_msgs" / "_built_by_build_tf2_msgs").is_file()
    for part in ("generator_c", "generator_py", "typesupport_c", "typesupport_fastrtps_c",
                 "typesupport_introspection_c"):
        assert (venv / "lib" / f"libtf2_msgs__rosidl_{part}.so").is_file(), part
    before = stamp.stat().st_mtime_ns
    run = _run()
    assert run.returncode == 0, run.stderr
    assert "up to date" in run.stderr and stamp.stat().st_mtime_ns == before


def test_a_foreign_tf2_msgs_is_left_alone(tmp_path: Path) -> None:
    pkg = _site(tmp_path) / "tf2_msgs"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("# from a wheel\n")
    run = _run("--venv", str(tmp_path), "--force")
    assert run.returncode == 0, run.stderr
    assert "not built by this script" in run.stderr
    assert sorted(p.name for p in pkg.iterdir()) == ["__init__.py"]
    assert not (tmp_path / "share").exists()


def test_a_venv_without_the_interfaces_fails_naming_them(tmp_path: Path) -> None:
    run = _run("--venv", str(tmp_path))
    assert run.returncode == 1
    assert "FAILED" in run.stderr and str(tmp_path / "share" / "geometry_msgs") in run.stderr
    assert not _site(tmp_path).exists()
