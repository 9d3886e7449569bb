"""Bad input gives one clear error naming the file; outputs appear whole or not at all."""
import json
import shutil

import numpy as np
import pytest

from tracker.io import InputError, Sequence, TrackFrame, read_tracks, write_tracks
from tracker.track import Track, TrackFormatError
from _synthetic_run import make_camera, write_video


def _copy_run(src, dst):
    dst.mkdir()
    for name in ("video.mp4", "camera.json"):
        shutil.copy(src / name, dst / name)
    return dst


def test_reads_a_directory_with_only_video_and_camera(passing_run, tmp_path):
    run = _copy_run(passing_run, tmp_path / "r")
    seq = Sequence(run)
    assert len(seq) == 40 and seq.fps == 10.0 and seq.size == (320, 240)
    frames = list(seq)
    assert [k for k, _ in frames] == list(range(40)) and frames[0][1].shape == (240, 320, 3)


def test_missing_video(passing_run, tmp_path):
    run = _copy_run(passing_run, tmp_path / "r")
    (run / "video.mp4").unlink()
    with pytest.raises(InputError, match=r"video\.mp4: file not found"):
        Sequence(run)


def test_corrupt_video(passing_run, tmp_path):
    run = _copy_run(passing_run, tmp_path / "r")
    (run / "video.mp4").write_bytes(b"\x00not a video" * 100)
    with pytest.raises(InputError, match=r"video\.mp4: (not a readable video|no decodable frame)"):
        Sequence(run)


@pytest.mark.parametrize("n_frames", [1])
def test_too_short_video(passing_run, tmp_path, n_frames):
    run = _copy_run(passing_run, tmp_path / "r")
    write_video(run / "video.mp4", [np.zeros((240, 320, 3), np.uint8)] * n_frames, 10.0)
    with pytest.raises(InputError, match=r"video\.mp4: 1 frame\(s\); a sequence needs at least 2"):
        Sequence(run)


def test_empty_video(passing_run, tmp_path):
    run = _copy_run(passing_run, tmp_path / "r")
    (run / "video.mp4").write_bytes(b"")
    with pytest.raises(InputError, match=r"video\.mp4"):
        Sequence(run)


def test_video_size_differs_from_camera(passing_run, tmp_path):
    run = _copy_run(passing_run, tmp_path / "r")
    (run / "camera.json").write_text(json.dumps(make_camera(640, 480).to_json_dict(fps=10)))
    with pytest.raises(InputError, match=r"frames are 320×240 but camera\.json says 640×480"):
        Sequence(run)


@pytest.mark.parametrize("edit, message", [
    # a missing field is named
    (lambda c: c.pop("K"), r"camera\.json: missing field\(s\) K"),
    # a singular K
    (lambda c: c.update(K=[[0, 0, 160], [0, 0, 120], [0, 0, 1]]), r"camera\.json: .*'K'"),
    # a bad fps
    (lambda c: c.update(fps=-3), r"camera\.json: 'fps'"),
    # R not a rotation
    (lambda c: c.update(R=[[1, 0, 0], [0, 1, 0], [0, 0, 2]]), r"camera\.json: .*'R'"),
])
def test_bad_camera(passing_run, tmp_path, edit, message):
    run = _copy_run(passing_run, tmp_path / "r")
    cam = json.loads((run / "camera.json").read_text())
    edit(cam)
    (run / "camera.json").write_text(json.dumps(cam))
    with pytest.raises(InputError, match=message):
        Sequence(run)


def test_camera_not_json(passing_run, tmp_path):
    run = _copy_run(passing_run, tmp_path / "r")
    (run / "camera.json").write_text("{oops")
    with pytest.raises(InputError, match=r"camera\.json: not valid JSON"):
        Sequence(run)


def test_not_a_directory(tmp_path):
    with pytest.raises(InputError, match="not a directory"):
        Sequence(tmp_path / "nowhere")


def test_tracks_round_trip(tmp_path):
    frames = [TrackFrame(0, (Track(1, (0, 0, 10, 10)), Track(2, (5, 5, 20, 30), ground_xy_m=(1, 2)))),
              TrackFrame(1, ())]
    write_tracks(tmp_path, frames, {"method": "x"})
    back = read_tracks(tmp_path)
    assert [len(f.tracks) for f in back] == [2, 0]
    assert back[0].tracks[1].ground_xy_m == (1.0, 2.0)
    # MOTChallenge: 1-based frame, left top width height in the ground truth's convention (bb_left = x1 + 1.5)
    assert (tmp_path / "tracks.txt").read_text().splitlines()[1].startswith("1,2,6.500,6.500,15.000,25.000,")


def test_tracks_txt_leaves_out_the_tracks_a_method_says_are_totally_hidden(tmp_path):
    frames = [TrackFrame(0, (Track(1, (0, 0, 10, 10), occlusion="total"), Track(2, (5, 5, 20, 30), occlusion="partial"),
                             Track(3, (40, 40, 50, 50))))]
    write_tracks(tmp_path, frames, {"method": "x"})
    assert [t.occlusion for t in read_tracks(tmp_path)[0].tracks] == ["total", "partial", None]  # tracks.jsonl: all
    assert [r.split(",")[1] for r in (tmp_path / "tracks.txt").read_text().splitlines()] == ["2", "3"]


@pytest.mark.parametrize("lines, message", [
    (['{"frame": 0, "tracks": []}', '{"frame": 2, "tracks": []}'], r":2: 'frame': expected 1"),
    (['{"frame": 0, "tracks": [{"id": 1}]}'], r":1: track: missing field 'bbox'"),
    (['{"frame": 0, "tracks": [{"id": 1, "bbox": [0,0,1,1]}, {"id": 1, "bbox": [2,2,3,3]}]}'], r"occurs twice"),
    (['not json'], r":1: not valid JSON"),
    ([], r"no frames"),
])
def test_bad_tracks_file(tmp_path, lines, message):
    p = tmp_path / "tracks.jsonl"
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match=message):
        read_tracks(p)


def test_track_validation():
    with pytest.raises(TrackFormatError, match="x2 > x1"):
        Track(1, (10, 0, 5, 5))
    with pytest.raises(TrackFormatError, match="'id'"):
        Track(0, (0, 0, 1, 1))
    with pytest.raises(TrackFormatError, match="occlusion"):
        Track(1, (0, 0, 1, 1), occlusion="hidden")
