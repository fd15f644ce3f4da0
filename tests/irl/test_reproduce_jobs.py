"""swarm-irl reproduce --jobs: settings side by side in their own processes give the figures
of the one-after-the-other run, and a SIGTERM to the command stops every setting."""
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from irl_trainer import cli

REPO = Path(__file__).resolve().parents[2]
TINY = ["--rounds", "1", "--robot-steps-per-round", "2000", "--ppo-epochs", "1",
        "--collect-episodes", "1", "--eval-episodes", "1", "--coverage-per-source", "200",
        "--epic-samples", "16", "--no-report", "--quiet"]


def reproduce(out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "irl_trainer.cli", "reproduce", "--out", str(out), *TINY, *extra]


def finals(out: Path) -> dict[str, dict]:
    summary = json.loads((out / "summary.json").read_text())
    return {f"{r['task']}_{r['mode']}": {k: v for k, v in r.items()
                                         if k not in ("wall_s", "metrics") and not k.endswith("_path")}
            for r in summary["settings"]}


def test_two_jobs_give_the_figures_of_one(tmp_path: Path) -> None:
    for jobs in ("1", "2"):
        proc = subprocess.run(reproduce(tmp_path / f"jobs{jobs}", "--jobs", jobs), cwd=REPO,
                              capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr[-3000:]
    assert json.loads((tmp_path / "jobs2" / "summary.json").read_text())["jobs"] == 2
    one, two = finals(tmp_path / "jobs1"), finals(tmp_path / "jobs2")
    assert set(one) == {"searching_segmented", "navigation_continuous"}
    assert one == two                             # the same seeds, the same numbers
    text = proc.stderr                            # the two-job run's log names each setting
    assert "[searching_segmented]" in text and "[navigation_continuous]" in text


def _alive(pid: int) -> bool:
    return Path(f"/proc/{pid}").exists()


def test_jobs_must_be_positive(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert cli.main(reproduce(tmp_path / "o", "--jobs", "0")[3:]) == 2
    assert capsys.readouterr().err.strip() == "swarm-irl: error: --jobs must be >= 1, got 0"
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("signum", [signal.SIGTERM])
def test_a_signal_to_the_command_stops_every_setting(tmp_path: Path, signum: int) -> None:
    out, err_path = tmp_path / "run", tmp_path / "stderr.txt"
    with open(err_path, "w") as err:
        child = subprocess.Popen(reproduce(out, "--jobs", "2", "--robot-steps-per-round", "400000"),
                                 cwd=REPO, stdout=subprocess.DEVNULL, stderr=err, text=True)
    try:
        deadline = time.monotonic() + 240
        while err_path.read_text().count("PPO on R_omega_0") < 2:      # both settings in PPO
            assert child.poll() is None, err_path.read_text()
            assert time.monotonic() < deadline, "the settings did not reach PPO within 240 s"
            time.sleep(0.2)
        log = err_path.read_text()
        pids = [int(line.split("process ")[1].split()[0]) for line in log.splitlines()
                if ": started in process " in line]
        assert len(pids) == 2, log
        child.send_signal(signum)
        code = child.wait(timeout=180)
    finally:
        if child.poll() is None:
            child.kill()
    stderr = err_path.read_text()
    assert code == 128 + signum, stderr
    assert "Traceback" not in stderr
    assert stderr.strip().splitlines()[-1] == (f"swarm-irl: interrupted by {signal.Signals(signum).name}; "
                                               f"the finished rounds are in {out}")
    for name in ("searching_segmented", "navigation_continuous"):
        assert f"[{name}]: interrupted; the finished rounds are in {out / name}" in stderr
    assert not [p for p in pids if _alive(p)], "a setting's process outlived the command"
