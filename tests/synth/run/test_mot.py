"""MOTChallenge rows and seqinfo.ini: the ground truth and a tracker's boxes in one pixel convention."""
import configparser

import pytest

from synth.run import SeqInfo, box_rows, gt_rows, track_rows
from tracker.track import Track

FRAME = {"frame": 0, "vehicles": [
    {"id": 4, "bbox_visible": [9.5, 19.5, 29.5, 49.5], "bbox_amodal": [5.5, 19.5, 29.5, 49.5],
     "occlusion": "partial", "visible_fraction": 0.5},
    {"id": 5, "bbox_visible": None, "bbox_amodal": [0.5, 0.5, 2.5, 2.5], "occlusion": "total",
     "visible_fraction": 0.0},
]}


def test_gt_rows_hold_the_scored_boxes_in_mot17_columns():
    rows = gt_rows(FRAME)
    # frame 1-based; pixel columns 10..29 → 1-based left 11, width 20; consider 1; class 3 (car); visibility
    assert rows[0] == "1,4,11.000,21.000,20.000,30.000,1,3,0.5000"
    # a totally occluded vehicle: its amodal box, consider flag 0 (ignored by MOTChallenge evaluation)
    assert rows[1] == "1,5,2.000,2.000,2.000,2.000,0,3,0.0000"


def test_track_rows_use_the_ground_truths_pixel_convention():
    # a tracker that reports exactly the visible box writes exactly the gt row's box
    (row,) = track_rows(0, [Track(id=9, bbox=(9.5, 19.5, 29.5, 49.5), score=0.8)])
    assert row == "1,9,11.000,21.000,20.000,30.000,0.8000,-1,-1,-1"
    assert row.split(",")[2:6] == gt_rows(FRAME)[0].split(",")[2:6]
    assert box_rows(4, [-1], [(0.25, 0.5, 10.0, 20.0)], [1.0]) == ["5,-1,1.750,2.000,9.750,19.500,1.0000,-1,-1,-1"]


def test_seqinfo_has_every_mot17_key(tmp_path):
    info = SeqInfo(name="passing", im_dir="frames", frame_rate=30.0, seq_length=180, im_width=320, im_height=240)
    (tmp_path / "seqinfo.ini").write_text(info.to_ini())
    ini = configparser.ConfigParser()
    ini.optionxform = str  # keep MOT17's camelCase keys
    ini.read(tmp_path / "seqinfo.ini")
    assert dict(ini["Sequence"]) == {"name": "passing", "imDir": "frames", "frameRate": "30", "seqLength": "180",
                                     "imWidth": "320", "imHeight": "240", "imExt": ".png"}


@pytest.mark.parametrize("field, value, message", [
    ("seq_length", 0, "seq_length"),                # an empty sequence
    ("frame_rate", -1.0, "frame_rate"),             # a negative rate
    ("name", "a=b", "name"),                        # breaks the ini syntax
    ("im_ext", "png", "im_ext"),                    # no dot
])
def test_seqinfo_refuses_bad_values(field, value, message):
    kw = dict(name="s", im_dir="frames", frame_rate=30.0, seq_length=10, im_width=32, im_height=24)
    kw[field] = value
    with pytest.raises(ValueError, match=message):
        SeqInfo(**kw)


def test_rows_are_1_based_at_any_frame_with_4_decimals_of_score_and_visibility():
    frame = {"frame": 41, "vehicles": [{"id": 12, "bbox_visible": [0.0, 1.0, 2.25, 3.5], "bbox_amodal": None,
                                        "visible_fraction": 0.123456}]}
    assert gt_rows(frame) == ["42,12,1.500,2.500,2.250,2.500,1,3,0.1235"]
    assert gt_rows({"frame": 3, "vehicles": []}) == []
    assert box_rows(0, [1, 2], [(0, 0, 1, 1), (1, 1, 3, 3)], [0.55556, 1]) == [
        "1,1,1.500,1.500,1.000,1.000,0.5556,-1,-1,-1", "1,2,2.500,2.500,2.000,2.000,1.0000,-1,-1,-1"]
    assert track_rows(9, []) == []


def test_seqinfo_writes_a_fractional_rate_and_its_own_extension():
    info = SeqInfo(name="s", im_dir="img1", frame_rate=29.97, seq_length=3, im_width=8, im_height=6, im_ext=".jpg")
    assert info.to_ini() == ("[Sequence]\nname=s\nimDir=img1\nframeRate=29.97\nseqLength=3\n"
                             "imWidth=8\nimHeight=6\nimExt=.jpg\n")


@pytest.mark.parametrize("field, value", [
    ("name", ""), ("name", 5), ("name", "a\nb"), ("im_dir", "x\ry"), ("im_dir", ""),
    ("frame_rate", 0), ("frame_rate", float("nan")), ("frame_rate", float("inf")), ("frame_rate", "30"),
    ("seq_length", True), ("seq_length", 1.5), ("im_width", 0), ("im_height", -2),
])
def test_seqinfo_refuses_every_bad_field(field, value):
    kw = dict(name="s", im_dir="frames", frame_rate=30.0, seq_length=10, im_width=32, im_height=24)
    kw[field] = value
    with pytest.raises(ValueError, match=f"seqinfo '{field}'"):
        SeqInfo(**kw)


def test_seqinfo_accepts_the_smallest_values():
    SeqInfo(name="s", im_dir="f", frame_rate=1, seq_length=1, im_width=1, im_height=1)


def test_trackeval_config_reads_our_runs_as_mot17():
    from synth.run import trackeval_config
    cfg = trackeval_config("gt", "tr", ["a", "b"], ["kalman2d"])
    assert cfg == {"GT_FOLDER": "gt", "TRACKERS_FOLDER": "tr", "TRACKERS_TO_EVAL": ["kalman2d"],
                   "SEQ_INFO": {"a": None, "b": None}, "SKIP_SPLIT_FOL": True, "TRACKER_SUB_FOLDER": "",
                   "GT_LOC_FORMAT": "{gt_folder}/{seq}/gt/gt.txt", "DO_PREPROC": False, "BENCHMARK": "MOT17",
                   "CLASSES_TO_EVAL": ["pedestrian"], "PRINT_CONFIG": False}
    assert trackeval_config("gt", "tr", ["a"])["TRACKERS_TO_EVAL"] is None


def test_seqinfo_accepts_any_one_line_name():
    info = SeqInfo(name="MOT17-X2 cam.1", im_dir="frames/XX", frame_rate=30, seq_length=1, im_width=1, im_height=1)
    assert "name=MOT17-X2 cam.1\nimDir=frames/XX\n" in info.to_ini()
