"""The paper-comparison figures (tracker.eval.features_comparison) on hand-made ground truth."""
from pathlib import Path

import numpy as np

from tracker.eval.features_comparison import points_on_vehicle, turn_window, vehicles_found
from tracker.eval.groundtruth import GroundTruth, GTFrame


def frame(k, boxes, occlusion=None, centres=None):
    n = len(boxes)
    b = np.asarray(boxes, float).reshape(n, 4)
    V = np.zeros((n, 16, 3))
    if centres is not None:
        V[:, :, :2] = np.asarray(centres, float)[:, None, :]
    return GTFrame(k, np.arange(1, n + 1), b, b, np.asarray(occlusion or [0] * n), np.ones(n), V)


def test_vehicles_found_counts_vehicles_holding_a_point():
    gt = GroundTruth(Path("x"), (
        frame(0, [[0, 0, 10, 10], [20, 0, 30, 10]]),
        frame(1, [[0, 0, 10, 10], [20, 0, 30, 10], [40, 0, 50, 10]], occlusion=[0, 0, 2]),
        frame(2, [[0, 0, 10, 10], [np.nan] * 4]),
    ))
    points = [np.array([[5.0, 5.0], [6.0, 6.0]]),       # both points in vehicle 1
              np.array([[25.0, 5.0], [45.0, 5.0]]),     # vehicle 2; vehicle 3 is totally occluded: not present
              np.zeros((0, 2))]
    present, found = vehicles_found(gt, points)
    assert present.tolist() == [2, 2, 1] and found.tolist() == [1, 1, 0]
    assert points_on_vehicle(gt, points, 1).tolist() == [2, 0, 0]
    assert points_on_vehicle(gt, points, 2).tolist() == [0, 1, -1]  # −1: not visible


def test_turn_window_finds_a_right_angle_turn():
    # east for 10 frames, a quarter circle over frames 10–19, north after
    xy = [(k, 0.0) for k in range(10)]
    xy += [(10 + 5 * np.sin(a), 5 - 5 * np.cos(a)) for a in np.linspace(0, np.pi / 2, 11)[1:]]
    xy += [(15.0, 5.0 + k) for k in range(1, 11)]
    gt = GroundTruth(Path("x"), tuple(frame(k, [[0, 0, 1, 1]], centres=[c]) for k, c in enumerate(xy)))
    start, end = turn_window(gt)
    assert 10 <= start <= 12 and 17 <= end <= 20
    straight = GroundTruth(Path("x"), tuple(frame(k, [[0, 0, 1, 1]], centres=[(k, 0.0)]) for k in range(20)))
    assert turn_window(straight) is None


def test_counted_vehicles_are_in_view_and_have_moved(tmp_path):
    """Counted: at most half of the projected model's box outside the image, and moving (≥ 0.5 m/s)
    in this or an earlier frame — a parked car counts once it drives off, and still counts when it
    stops again."""
    import json

    from tracker.eval.features_comparison import counted_vehicles

    (tmp_path / "camera.json").write_text(json.dumps({"width": 100, "height": 80}))

    def vehicle(vid, x1, speed):
        uv = [[x1, 10.0], [x1 + 20.0, 10.0], [x1 + 20.0, 20.0], [x1, 20.0]]
        return {"id": vid, "speed_mps": speed, "vertices_image": uv}

    frames = [
        [vehicle(1, 40, 0.0), vehicle(2, 40, 5.0), vehicle(3, -15, 5.0)],   # 1 parked; 3 is ¾ outside
        [vehicle(1, 40, 0.4), vehicle(2, 40, 5.0), vehicle(3, -5, 5.0)],    # 1 creeps below 0.5 m/s; 3 ¼ outside
        [vehicle(1, 41, 0.6), vehicle(2, 40, 0.0), vehicle(3, 5, 5.0)],     # 1 moves; 2 has stopped
        [vehicle(1, 42, 0.0), vehicle(2, 40, 0.0), vehicle(3, 90, 5.0)],    # 1 stopped again; 3 half out (τ = ½)
    ]
    (tmp_path / "ground_truth.jsonl").write_text("".join(json.dumps({"frame": k, "vehicles": v}) + "\n"
                                                         for k, v in enumerate(frames)))
    gt = GroundTruth(tmp_path, tuple(frame(k, [[0, 0, 10, 10]] * 3) for k in range(4)))
    flags = [f.tolist() for f in counted_vehicles(tmp_path, gt)]
    assert flags == [[False, True, False], [False, True, True], [True, True, True], [True, True, False]]
