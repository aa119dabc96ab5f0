"""The output helpers: one JSON policy, atomic writes that keep the user's umask and leave nothing behind."""

import json
import math
import os

import numpy as np
import pytest

from shuntcircuit._io import jsonable, write_json_atomic, write_text_atomic


def test_jsonable_policy():
    data = {
        "a": np.float64(1.5),
        "b": [math.inf, -math.inf, math.nan],
        "c": 2 + 3j,
        "d": np.arange(2),
        "e": (np.bool_(True), np.int64(3)),
    }
    out = jsonable(data)
    assert out == {"a": 1.5, "b": ["inf", "-inf", None], "c": [2.0, 3.0], "d": [0, 1], "e": [True, 3]}
    json.dumps(out, allow_nan=False)  # strict JSON: no NaN or Infinity tokens


@pytest.mark.parametrize(("umask", "mode"), [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_written_files_keep_the_users_umask(tmp_path, umask, mode):
    old = os.umask(umask)
    try:
        p = write_text_atomic(tmp_path / "x.txt", "hello\n")
    finally:
        os.umask(old)
    assert (p.stat().st_mode & 0o777) == mode


def test_a_failed_write_leaves_nothing_behind(tmp_path):
    with pytest.raises(UnicodeEncodeError):
        write_text_atomic(tmp_path / "x.txt", "caf\u00e9\n")  # netlists and summaries are ASCII
    assert list(tmp_path.iterdir()) == []
    write_json_atomic(tmp_path / "y.json", {"z": math.inf})
    assert json.loads((tmp_path / "y.json").read_text()) == {"z": "inf"}
    assert [p.name for p in tmp_path.iterdir()] == ["y.json"]
