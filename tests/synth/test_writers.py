"""Writers: H.264 video, masks, MOTChallenge rows."""
import cv2
import numpy as np
import pytest

from synth.writers import OutputError, VideoWriter, mot_rows, read_video_frames, write_mask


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
