"""The run format's video writer and masks."""
import cv2
import numpy as np
import pytest

from synth.outputs import OutputError
from synth.run import VideoWriter, read_video_frames, write_mask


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


def test_bgr_frames_with_an_odd_size_are_cropped_when_asked(tmp_path):
    path = tmp_path / "o.mp4"
    img = np.zeros((49, 65, 3), np.uint8)
    img[..., 2] = 220  # red in BGR
    with VideoWriter(path, 65, 49, 25.0, channel_order="bgr", crop_to_even=True) as w:
        for _ in range(3):
            w.write(img)
    (first, *_) = read_video_frames(path)
    assert first.shape == (48, 64, 3)
    assert first[..., 0].mean() > 180 and first[..., 2].mean() < 40  # read back as RGB: red


def test_unknown_channel_order_is_refused(tmp_path):
    with pytest.raises(ValueError, match="channel_order"):
        VideoWriter(tmp_path / "v.mp4", 64, 48, 30.0, channel_order="yuv")


def test_jsonl_and_json_writers(tmp_path):
    import json

    from synth.run import JsonlWriter, write_json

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


def _top_level_boxes(path) -> list[str]:
    """The MP4's top-level box types in file order (size: 4 bytes big-endian, then the type)."""
    data, boxes, at = path.read_bytes(), [], 0
    while at + 8 <= len(data):
        size = int.from_bytes(data[at:at + 4], "big")
        boxes.append(data[at + 4:at + 8].decode("latin-1"))
        if size == 1:  # 64-bit size follows the type
            size = int.from_bytes(data[at + 8:at + 16], "big")
        if size < 8:
            break
        at += size
    return boxes


@pytest.mark.parametrize("faststart, first", [
    (False, "mdat"),  # the default (a run's video.mp4): the index after the data, bytes as before
    (True, "moov"),   # the bench's overlays: the index first, a browser plays while loading
])
def test_faststart_puts_the_index_first_only_when_asked(tmp_path, faststart, first):
    path = tmp_path / "v.mp4"
    with VideoWriter(path, 32, 16, 25.0, faststart=faststart) as w:
        for k in range(3):
            w.write(np.full((16, 32, 3), 60 * k, np.uint8))
    boxes = _top_level_boxes(path)
    assert {"moov", "mdat"} <= set(boxes)
    assert min(("moov", "mdat"), key=boxes.index) == first
    assert len(read_video_frames(path)) == 3
