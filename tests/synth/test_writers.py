"""Writers: atomic run directory, H.264 video, masks, MOTChallenge rows."""
import cv2
import numpy as np
import pytest

from synth.writers import AtomicRunDir, OutputError, VideoWriter, mot_rows, read_video_frames, write_mask


def test_atomic_dir_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "run"
    with pytest.raises(RuntimeError):
        with AtomicRunDir(target) as tmp:
            (tmp / "half.txt").write_text("x")
            raise RuntimeError("interrupted")
    assert not target.exists() and list(tmp_path.iterdir()) == []


def test_atomic_dir_replaces_a_finished_run_but_not_other_data(tmp_path):
    target = tmp_path / "run"
    with AtomicRunDir(target) as tmp:
        (tmp / "run.json").write_text("{}")
        (tmp / "a.txt").write_text("1")
    with AtomicRunDir(target) as tmp:
        (tmp / "run.json").write_text("{}")
    assert sorted(p.name for p in target.iterdir()) == ["run.json"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]
    other = tmp_path / "precious"
    other.mkdir()
    (other / "thesis.tex").write_text("…")
    with pytest.raises(OutputError, match="not a synth run"):
        AtomicRunDir(other)


def test_h264_video_reads_back_with_opencv(tmp_path):
    path = tmp_path / "v.mp4"
    w = VideoWriter(path, 64, 48, 30.0)
    rng = np.random.default_rng(0)
    frames = []
    for k in range(5):
        img = np.full((48, 64, 3), 40 * k, np.uint8)
        img[10:30, 10 + 5 * k:30 + 5 * k] = (250, 20, 20)
        frames.append(img)
        w.write(img)
    w.close()
    cap = cv2.VideoCapture(str(path))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 5
    fourcc = int(cap.get(cv2.CAP_PROP_FOURCC)).to_bytes(4, "little").decode()
    assert fourcc.lower() in ("avc1", "h264")
    back = read_video_frames(path)
    assert len(back) == 5
    for a, b in zip(frames, back):
        assert np.abs(a.astype(int) - b.astype(int)).mean() < 4  # lossy but close


def test_odd_size_refused(tmp_path):
    with pytest.raises(OutputError, match="even frame size"):
        VideoWriter(tmp_path / "v.mp4", 65, 48, 30.0)


def test_mask_is_lossless_16_bit(tmp_path):
    m = np.zeros((20, 30), np.uint16)
    m[2:5, 3:9] = 1
    m[10:12, 10:20] = 300  # above 8 bits
    write_mask(tmp_path / "m.png", m)
    back = cv2.imread(str(tmp_path / "m.png"), cv2.IMREAD_UNCHANGED)
    assert back.dtype == np.uint16 and np.array_equal(back, m)


def test_mot_rows_convention():
    fgt = {"frame": 0, "vehicles": [
        {"id": 4, "bbox_amodal": [9.5, 19.5, 29.5, 49.5], "occlusion": "partial", "visible_fraction": 0.5},
        {"id": 5, "bbox_amodal": [0.5, 0.5, 2.5, 2.5], "occlusion": "total", "visible_fraction": 0.0},
    ]}
    rows = mot_rows(fgt)
    # pixel columns 10..29 → 1-based left 11, width 20
    assert rows[0] == "1,4,11.00,21.00,20.00,30.00,1,3,0.5000"
    assert rows[1].split(",")[6] == "0"  # totally occluded: ignored by MOT evaluation


def test_unwritable_target_is_a_clear_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(OutputError, match="not a directory"):
        AtomicRunDir(blocker)
    with pytest.raises(OutputError, match="cannot"):
        with AtomicRunDir("/proc/synth-test-run"):
            pass


def test_kitti_rows_have_17_columns_and_camera_frame_location():
    from synth.camera import Camera
    from synth.writers import kitti_rows

    cam = Camera.look_at([0.0, -20.0, 8.0], [0.0, 10.0, 0.0], 640, 480, hfov_deg=60.0)
    shape = {"length": 4.7, "width": 1.8, "clearance": 0.2, "roof_height": 1.25}
    v = {"id": 7, "type": "sedan", "shape": shape, "pose": {"x": 1.0, "y": 5.0, "yaw": 0.3},
         "bbox_amodal": [99.5, 49.5, 199.5, 99.5], "occlusion": "partial", "visible_fraction": 0.4,
         "vertices_image": [[150.0, 70.0]] * 15 + [[None, None]]}
    (row,) = kitti_rows({"frame": 3, "vehicles": [v]}, cam.R, cam.t, cam.width, cam.height)
    cols = row.split()
    assert len(cols) == 17
    assert cols[:3] == ["3", "7", "Car"] and cols[4] == "2"  # partial with < 50 % visible
    assert float(cols[3]) == pytest.approx(1 / 16, abs=0.01)  # one vertex of 16 outside (behind the camera)
    assert [float(c) for c in cols[6:10]] == [100.0, 50.0, 199.0, 99.0]  # integer pixel box
    loc = np.array([float(c) for c in cols[13:16]])
    np.testing.assert_allclose(loc, cam.world_to_camera(np.array([1.0, 5.0, 0.0])), atol=1e-3)
    assert float(cols[10]) == pytest.approx(1.45) and float(cols[12]) == pytest.approx(4.7)


@pytest.mark.parametrize("yaw, ry", [
    (0.0, 0.0),  # heading world +x = camera +x: ry = 0
    (np.pi / 2, -np.pi / 2),  # heading world +y = camera +z (away): ry = −π/2
    (np.pi, np.pi),  # heading −x
])
def test_kitti_angles_and_occlusion_codes_on_a_level_camera(yaw, ry):
    from synth.camera import Camera
    from synth.writers import KITTI_TYPES, kitti_rows

    # level camera at 1.5 m looking along world +y: camera x = world x, y = −(z − 1.5), z = world y
    cam = Camera.look_at([0.0, 0.0, 1.5], [0.0, 10.0, 1.5], 640, 480, hfov_deg=60.0)
    shape = {"length": 4.1, "width": 1.75, "clearance": 0.18, "roof_height": 1.3}
    rows = []
    for occlusion, fraction in [("normal", 1.0), ("partial", 0.5), ("partial", 0.49), ("total", 0.0)]:
        rows.append({"id": 2, "type": "minivan", "shape": shape, "pose": {"x": 2.0, "y": 10.0, "yaw": yaw},
                     "bbox_amodal": [10.5, 20.5, 30.5, 40.5], "occlusion": occlusion,
                     "visible_fraction": fraction, "vertices_image": [[100.0, 100.0]] * 16})
    rows.append(dict(rows[0], bbox_amodal=None))  # not in the image: no row
    out = kitti_rows({"frame": 0, "vehicles": rows}, cam.R, cam.t, cam.width, cam.height)
    assert len(out) == 4
    cols = [r.split() for r in out]
    assert [c[4] for c in cols] == ["0", "1", "2", "3"]
    assert cols[0][:4] == ["0", "2", KITTI_TYPES["minivan"], "0.00"] and KITTI_TYPES["minivan"] == "Van"
    got_ry = float(cols[0][16])
    assert abs((got_ry - ry + np.pi) % (2 * np.pi) - np.pi) < 1e-4
    # alpha = ry − atan2(x, z) of the location (2, 1.5, 10), wrapped to [−π, π)
    alpha = (ry - np.arctan2(2.0, 10.0) + np.pi) % (2 * np.pi) - np.pi
    assert float(cols[0][5]) == pytest.approx(alpha, abs=1e-4)
    np.testing.assert_allclose([float(c) for c in cols[0][13:16]], [2.0, 1.5, 10.0], atol=1e-3)
    assert [float(c) for c in cols[0][10:13]] == [1.48, 1.75, 4.1]
    assert [float(c) for c in cols[0][6:10]] == [11.0, 21.0, 30.0, 40.0]


def test_mot_rows_are_one_based_with_the_amodal_box_and_visibility():
    fgt = {"frame": 41, "vehicles": [
        {"id": 9, "bbox_amodal": [-0.5, 99.5, 3.5, 100.5], "occlusion": "normal", "visible_fraction": 0.97123},
        {"id": 3, "bbox_amodal": None, "occlusion": "total", "visible_fraction": 0.0},
    ]}
    assert mot_rows(fgt) == ["42,9,1.00,101.00,4.00,1.00,1,3,0.9712"]


def test_jsonl_and_json_writers(tmp_path):
    import json

    from synth.writers import JsonlWriter, write_json

    w = JsonlWriter(tmp_path / "a.jsonl")
    w.write({"frame": 0, "v": [1, 2]})
    w.write({"frame": 1})
    w.close()
    assert (tmp_path / "a.jsonl").read_text() == '{"frame":0,"v":[1,2]}\n{"frame":1}\n'
    write_json(tmp_path / "b.json", {"b": 1, "a": [1]})
    text = (tmp_path / "b.json").read_text()
    assert text.endswith("}\n") and list(json.loads(text)) == ["b", "a"] and '\n  "b": 1' in text


def test_video_keeps_the_frame_rate_and_size(tmp_path):
    import av

    path = tmp_path / "v.mp4"
    w = VideoWriter(path, 32, 16, 29.97)
    for k in range(3):
        w.write(np.full((16, 32, 3), 60 * k, np.uint8))
    w.close()
    assert w.frames == 3
    with av.open(str(path)) as c:
        s = c.streams.video[0]
        assert (s.width, s.height) == (32, 16)
        assert float(s.average_rate) == pytest.approx(29.97, abs=1e-3)
        assert s.codec_context.name in ("h264", "libx264")
