"""The lossless small files of a run: indented JSON, one-object-per-line JSONL, 16-bit masks."""
import json

import cv2
import numpy as np
import pytest

from synth.outputs import OutputError
from synth.run import JsonlWriter, write_json, write_mask


def test_json_is_indented_in_the_given_key_order_with_one_trailing_newline(tmp_path):
    path = tmp_path / "run.json"
    write_json(path, {"b": 1, "a": [1, 2]})
    assert path.read_text() == '{\n  "b": 1,\n  "a": [\n    1,\n    2\n  ]\n}\n'
    write_json(str(path), [])  # a str path too; replaces the file
    assert path.read_text() == "[]\n"


def test_jsonl_is_one_compact_object_per_line(tmp_path):
    path = tmp_path / "ground_truth.jsonl"
    with JsonlWriter(path) as w:
        w.write({"frame": 0, "vehicles": [1, 2]})
        w.write({"frame": 1, "name": "é"})
    text = path.read_text(encoding="utf-8")
    assert text == '{"frame":0,"vehicles":[1,2]}\n{"frame":1,"name":"\\u00e9"}\n'
    assert [json.loads(line)["frame"] for line in text.splitlines()] == [0, 1]
    assert w._f.closed  # the context closes the file


def test_jsonl_close_flushes_without_a_context(tmp_path):
    path = tmp_path / "tracks.jsonl"
    w = JsonlWriter(str(path))
    w.write({"a": 1})
    w.close()
    assert path.read_text() == '{"a":1}\n'


def test_mask_is_lossless_16_bit(tmp_path):
    ids = np.array([[0, 1, 300], [65535, 7, 0]], dtype=np.int64)
    path = tmp_path / "000000.png"
    write_mask(path, ids)
    back = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    assert back.dtype == np.uint16 and np.array_equal(back, ids)


def test_a_mask_that_cannot_be_written_is_an_error(tmp_path):
    with pytest.raises(OutputError, match="could not write the mask"):
        write_mask(tmp_path / "no_such_dir" / "000000.png", np.zeros((2, 2), np.uint16))
