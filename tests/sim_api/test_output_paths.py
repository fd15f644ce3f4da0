"""Output paths are checked before any work, with one message naming the option (no bare Errno)."""
from pathlib import Path

import pytest

from epuck_sim.output_paths import OutputPathError, check_output_dir, check_output_file


def test_a_directory_is_created_and_a_file_in_the_way_is_named(tmp_path: Path) -> None:
    check_output_dir(tmp_path / "a" / "b")
    assert (tmp_path / "a" / "b").is_dir()
    blocker = tmp_path / "blocker"
    blocker.write_text("x")
    with pytest.raises(OutputPathError, match=f"--out {blocker} is a file, not a directory"):
        check_output_dir(blocker)
    with pytest.raises(OutputPathError, match=f"--run {blocker / 'r'}: {blocker} is a file, not a directory"):
        check_output_dir(blocker / "r", "--run")
    check_output_dir(tmp_path / "bag", create=False)            # a writer makes it later
    assert not (tmp_path / "bag").exists()


def test_a_directory_that_cannot_be_created_says_why() -> None:
    with pytest.raises(OutputPathError, match=r"--out /proc/no_such_dir/run: cannot create the directory \(No such file"):
        check_output_dir(Path("/proc/no_such_dir/run"))
    with pytest.raises(OutputPathError, match=r"--out /proc/no_such_dir/x.json: /proc/no_such_dir: cannot create"):
        check_output_file(Path("/proc/no_such_dir/x.json"))


def test_an_output_file_must_not_be_a_directory(tmp_path: Path) -> None:
    with pytest.raises(OutputPathError, match="is a directory, expected a file path"):
        check_output_file(tmp_path, "--render")
    check_output_file(tmp_path / "new" / "x.json")
    assert (tmp_path / "new").is_dir()
