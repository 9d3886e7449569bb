"""Methods and detectors from other packages, through entry points: a fake distribution
(``*.dist-info`` with ``entry_points.txt``) written into a directory put on sys.path."""
import json
import sys

import pytest

from tracker.anchors import ANCHORS
from tracker.cli import main
from tracker.detectors import REGISTRY as DETECTORS
from tracker.methods import REGISTRY as METHODS
from tracker.methods import PluginError, get_method

PLUGIN = '''
from dataclasses import dataclass

import numpy as np

from tracker.detections import FrameDetections
from tracker.detectors import Detector
from tracker.methods import Method
from tracker.track import Track


@dataclass(frozen=True)
class TinyParams:
    iou_min: float = 0.3


def _iou(a, b):
    w = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    h = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    i = w * h
    return i / ((a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - i)


class TinyIoU(Method):
    """Greedy IoU association of the given detections with last frame's tracks."""

    name = "tinyiou"
    summary = "greedy IoU of given detections (a test plugin)"
    Params = TinyParams
    accepts_detections = True
    needs_detections = True

    def __init__(self, camera, fps, params=None):
        super().__init__(camera, fps, params)
        self._next_id = 1
        self._last = {}

    def update(self, frame_bgr, detections=None):
        free, now = dict(self._last), {}
        for b in detections.bbox_px.tolist():
            best = max(free, key=lambda i: _iou(free[i], b), default=None)
            if best is None or _iou(free[best], b) < self.params.iou_min:
                best, self._next_id = self._next_id, self._next_id + 1
            else:
                del free[best]
            now[best] = b
        self._last = now
        return [Track(id=i, bbox=tuple(b)) for i, b in now.items()]


class Centre(Detector):
    """One box in the middle of every frame."""

    name = "centre"
    summary = "one box in the middle of the image (a test plugin)"
    Params = TinyParams

    def detect(self, frame, frame_bgr):
        W, H = self.camera.width, self.camera.height
        return FrameDetections(frame, np.array([[W / 4, H / 4, W / 2, H / 2]]), np.ones(1))


class NotAMethod:
    name = "stray"


class Misnamed(TinyIoU):
    name = "something-else"
'''


@pytest.fixture
def plugin(tmp_path, monkeypatch):
    """Installs the distribution 'tiny-tracker' (module tiny_tracker_plugin) on sys.path."""
    (tmp_path / "tiny_tracker_plugin.py").write_text(PLUGIN)
    dist = tmp_path / "tiny_tracker-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: tiny-tracker\nVersion: 0.1\n")
    entry_points = {"traffic_synth.methods": ["tinyiou = tiny_tracker_plugin:TinyIoU"],
                    "traffic_synth.detectors": ["centre = tiny_tracker_plugin:Centre"]}

    def write(extra_methods=()):
        groups = dict(entry_points)
        groups["traffic_synth.methods"] = entry_points["traffic_synth.methods"] + list(extra_methods)
        (dist / "entry_points.txt").write_text(
            "".join(f"[{g}]\n" + "\n".join(lines) + "\n\n" for g, lines in groups.items()))

    write()
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "tiny_tracker_plugin", raising=False)
    for reg in (METHODS, DETECTORS):
        monkeypatch.setattr(reg, "_loaded", {})
    return write


def test_a_plugin_method_and_detector_are_listed(plugin, capsys):
    assert main(["methods"]) == 0
    names = [l.split()[0] for l in capsys.readouterr().out.splitlines() if not l.startswith(("(", " ", "optional"))]
    anchors = [a.name for a in ANCHORS if a.installed]  # built in when their library is installed
    assert names == ["kalman2d", "klt", "features", "kcmk3d", "pf3d", *anchors, "tinyiou"]
    assert main(["detectors"]) == 0
    assert [l.split()[0] for l in capsys.readouterr().out.splitlines()] == ["mog2", "oracle", "centre"]
    assert get_method("tinyiou").__module__ == "tiny_tracker_plugin"


def test_a_plugin_method_tracks_oracle_detections_and_is_scored(plugin, passing_run, tmp_path, capsys):
    dets, out = tmp_path / "dets", tmp_path / "tracks"
    assert main(["detect", str(passing_run), "--detector", "oracle", "-o", str(dets)]) == 0
    assert main(["run", str(passing_run), "-m", "tinyiou", "--detections", str(dets), "-o", str(out)]) == 0
    assert main(["eval", str(passing_run), str(out)]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["method"] == "tinyiou" and m["overall"]["DetA"] == pytest.approx(1.0)
    assert m["overall"]["HOTA"] > 0.9


def test_a_plugin_detector_feeds_a_builtin_method(plugin, passing_run, tmp_path):
    dets = tmp_path / "dets"
    assert main(["detect", str(passing_run), "--detector", "centre", "-o", str(dets)]) == 0
    info = json.loads((dets / "detect.json").read_text())
    assert info["detector"] == "centre" and info["uses_ground_truth"] is False
    assert main(["run", str(passing_run), "-m", "kalman2d", "--detections", str(dets), "-o", str(tmp_path / "t")]) == 0


def test_a_detections_only_method_needs_detections(plugin, passing_run, tmp_path, capsys):
    assert main(["run", str(passing_run), "-m", "tinyiou", "-o", str(tmp_path / "t")]) == 2
    assert "tracks given detections only; pass --detections" in capsys.readouterr().err
    assert not (tmp_path / "t").exists()


@pytest.mark.parametrize("entry, message", [
    ("broken = tiny_tracker_missing:Nothing", "cannot be loaded (ModuleNotFoundError"),
    ("stray = tiny_tracker_plugin:NotAMethod", "expected a subclass of tracker.methods.base.Method"),
    ("misnamed = tiny_tracker_plugin:Misnamed", "must equal the entry point's name 'misnamed', found 'something-else'"),
    ("kalman2d = tiny_tracker_plugin:TinyIoU", "named like the built-in method 'kalman2d'"),
])
def test_an_unusable_plugin_is_named_and_the_builtins_still_work(plugin, passing_run, tmp_path, capsys, entry, message):
    plugin([entry])
    assert main(["methods"]) == 2
    captured = capsys.readouterr()
    assert "distribution 'tiny-tracker'" in captured.err and message in captured.err
    assert "tinyiou" in captured.out and "kalman2d" in captured.out
    name = entry.split()[0]
    if name != "kalman2d":
        with pytest.raises(PluginError, match="tiny-tracker"):
            get_method(name)
        assert main(["run", str(passing_run), "-m", name, "-o", str(tmp_path / "x")]) == 2
    assert get_method("kalman2d").__module__ == "tracker.methods.kalman2d"


def test_unknown_method_mentions_the_entry_point_group(capsys, passing_run, tmp_path):
    assert main(["run", str(passing_run), "-m", "deepsort", "-o", str(tmp_path / "x")]) == 2
    assert "traffic_synth.methods" in capsys.readouterr().err
