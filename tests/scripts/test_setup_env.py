"""scripts/setup_env.sh in real bash processes: sourced it leaves the caller's shell as it was,
run as a script or on a failed install it fails loudly, and the scripts that use it still work."""
from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SETUP = ROOT / "scripts" / "setup_env.sh"


def _bash(script: str, cwd: Path = ROOT, env: dict | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    base = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "SHELLOPTS", "BASHOPTS")}
    return subprocess.run(["bash", "-c", script], cwd=cwd, capture_output=True, text=True, timeout=timeout,
                          env={**base, **(env or {})})


def _options_around(cwd: Path, prefix: str, setup: Path, env: dict | None = None
                    ) -> tuple[str, str, subprocess.CompletedProcess]:
    """`set -o` before and after sourcing `setup` in one bash, then probes of the shell left behind."""
    out = _bash(f"{prefix}\nset -o > before.opts\n. '{setup}'\necho rc=$?\nset -o > after.opts\n"
                "false; echo still-here\n"
                "declare -F _swarm_irl_install >/dev/null && echo leaked-function\n"
                "[ -n \"${_swarm_irl_root+x}${_swarm_irl_opts+x}\" ] && echo leaked-variable\n"
                "echo \"unset:${SWARM_IRL_SURELY_UNSET_VARIABLE}:ok\"\n", cwd=cwd, env=env)
    return (cwd / "before.opts").read_text(), (cwd / "after.opts").read_text(), out


@pytest.fixture()
def fake_root(tmp_path: Path) -> Path:
    """A copy of the script in a tree whose install must fail (PYTHON is not a Python)."""
    (tmp_path / "scripts").mkdir()
    shutil.copy(SETUP, tmp_path / "scripts" / "setup_env.sh")
    (tmp_path / "requirements.txt").write_text("numpy\n")
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "setup.py").write_text("")
    (tmp_path / "pkg" / "package.xml").write_text("")
    return tmp_path


def test_sourcing_keeps_the_callers_options_and_activates(tmp_path: Path):
    before, after, out = _options_around(tmp_path, "", SETUP)
    assert "rc=0" in out.stdout, out.stderr
    assert before.strip() and before == after
    assert "still-here" in out.stdout                      # no errexit left behind
    assert "unset::ok" in out.stdout                       # no nounset left behind
    assert "leaked" not in out.stdout
    probe = _bash(f". '{SETUP}'; command -v python; echo \"ament=$AMENT_PREFIX_PATH rmw=$RMW_IMPLEMENTATION\"")
    assert probe.returncode == 0, probe.stderr
    assert probe.stdout.splitlines()[0] == str(ROOT / ".venv" / "bin" / "python")
    assert f"ament={ROOT / '.venv'}" in probe.stdout and "rmw=rmw_fastrtps_cpp" in probe.stdout


def test_sourcing_from_a_strict_script_keeps_strict_mode(tmp_path: Path):
    before, after, out = _options_around(tmp_path, "set -euo pipefail", SETUP)
    assert "rc=0" in out.stdout and before == after
    for option in ("errexit", "nounset", "pipefail"):
        assert any(line.split() == [option, "on"] for line in after.splitlines()), option
    assert "still-here" not in out.stdout                   # set -e still stops that script


def test_failed_install_sourced_interactively_returns_1_and_keeps_the_shell(fake_root: Path):
    before, after, out = _options_around(fake_root, "", fake_root / "scripts" / "setup_env.sh",
                                         env={"PYTHON": "false"})
    assert "rc=1" in out.stdout
    assert "[setup] FAILED" in out.stderr and str(fake_root / ".venv") in out.stderr
    assert before == after and "still-here" in out.stdout and "leaked" not in out.stdout


def test_failed_install_stops_a_strict_script_and_fails_as_a_script(fake_root: Path):
    setup = fake_root / "scripts" / "setup_env.sh"
    out = _bash(f"set -e; . '{setup}'; echo not-reached", env={"PYTHON": "false"})
    assert out.returncode != 0 and "not-reached" not in out.stdout and "[setup] FAILED" in out.stderr
    run = subprocess.run(["bash", str(setup)], capture_output=True, text=True, env={**os.environ, "PYTHON": "false"},
                         timeout=60)
    assert run.returncode != 0
    assert not (fake_root / ".venv" / ".swarm_irl_stamp").exists()


def test_script_mode_installs_only_and_exits_0():
    run = subprocess.run(["bash", str(SETUP)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr


@pytest.mark.parametrize("command", [["bash", "scripts/test.sh"], ["bash", ".ci/run"]])
def test_test_entry_points_still_reach_pytest(command):
    # `-p no:python` turns test collection off: pytest starts on tests/ from the venv, runs
    # nothing (exit 5) and stops at once, instead of running the whole suite here.
    run = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=300,
                         env={**os.environ, "PYTEST_ADDOPTS": "-p no:python"})
    assert run.returncode == 5, run.stdout + run.stderr
    assert "no tests ran" in run.stdout


def test_main_entry_point_still_reaches_swarm_irl():
    run = subprocess.run(["bash", "scripts/main.sh", "--help"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert "reproduce" in run.stdout


def test_overlay_sources_in_a_shell_that_sourced_setup_env(tmp_path: Path):
    # The overlay's setup.bash reads unset variables (COLCON_TRACE, ...): it must not kill a
    # shell that sourced setup_env.sh, and a failing command afterwards must not close it.
    build = subprocess.run(["bash", "scripts/build_overlay.sh", "--build-base", str(tmp_path / "build"),
                            "--install-base", str(tmp_path / "install")], cwd=ROOT, capture_output=True, text=True,
                           timeout=600, env={**os.environ, "COLCON_LOG_PATH": str(tmp_path / "log")})
    assert build.returncode == 0, build.stdout[-2000:] + build.stderr[-2000:]
    out = _bash(f". '{SETUP}'; set -o > {tmp_path}/a.opts; . '{tmp_path}/install/setup.bash'; echo overlay-rc=$?; "
                f"false; echo still-here; command -v sim_node >/dev/null; echo \"$AMENT_PREFIX_PATH\"")
    assert "overlay-rc=0" in out.stdout and "still-here" in out.stdout, out.stderr
    assert str(tmp_path / "install") in out.stdout
    assert "unbound variable" not in out.stderr
