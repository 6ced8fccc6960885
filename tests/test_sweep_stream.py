"""What a sweep's workers send back, and tasks.jsonl written as the records arrive."""

import json
import pickle

import pytest

from youbot_capstone import sweep
from youbot_capstone.sweep import SweepOptions, random_task_dict, run_one, task_toml
from youbot_capstone.task import dumps_toml


def test_a_right_task_comes_back_without_its_task_file_and_small():
    o = run_one((11, 2, SweepOptions()))
    assert o.ok and o.toml == ""
    assert len(pickle.dumps(o)) < 1000  # verdict, problems and figures only
    assert task_toml(11, 2) == dumps_toml(random_task_dict(11, 2))


def test_records_are_written_in_task_order_once_each(tmp_path):
    path = tmp_path / "tasks.jsonl"
    with sweep._RecordWriter(path) as w:
        for i in (2, 0, 0, 3, 1, 2, 4):  # out of order, two reported twice (rescheduled)
            w.add(i, {"index": i})
            assert not path.exists()  # only the temporary name until the end
    assert [json.loads(line)["index"] for line in path.read_text().splitlines()] == [0, 1, 2, 3, 4]
    assert list(tmp_path.iterdir()) == [path]


def test_an_interrupted_sweep_leaves_no_records_file(tmp_path):
    path = tmp_path / "tasks.jsonl"
    with pytest.raises(KeyboardInterrupt), sweep._RecordWriter(path) as w:
        w.add(0, {"index": 0})
        raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []
