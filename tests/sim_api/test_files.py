"""The shared writers: atomic (old or new file, never half), standard JSON (no NaN)."""
import json
import math
from pathlib import Path

import numpy as np
import pytest

from epuck_sim.files import atomic_write_bytes, jsonable, write_json


def test_json_is_standard_whatever_the_values(tmp_path: Path) -> None:
    data = {"nan": math.nan, "inf": -math.inf, "np": np.float32(0.5), "arr": np.arange(3), "path": tmp_path,
            1: (1, 2)}
    path = write_json(tmp_path / "sub" / "x.json", data)
    text = path.read_text()
    assert "NaN" not in text and "Infinity" not in text
    assert json.loads(text) == {"nan": None, "inf": None, "np": 0.5, "arr": [0, 1, 2], "path": str(tmp_path),
                                "1": [1, 2]}
    assert jsonable([np.int64(3)]) == [3]


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path: Path, monkeypatch) -> None:
    target = atomic_write_bytes(tmp_path / "a.bin", b"old")

    def boom(*_a):
        raise OSError("disk full")
    monkeypatch.setattr("epuck_sim.files.os.replace", boom)
    with pytest.raises(OSError, match="disk full"):
        atomic_write_bytes(target, b"new")
    assert target.read_bytes() == b"old" and [p.name for p in tmp_path.iterdir()] == ["a.bin"]
