"""The oracle detector: exact at zero noise, each degradation at its rate, seeded."""
import json
from pathlib import Path

import numpy as np
import pytest

from synth.camera import Camera
from tracker.cli import main
from tracker.detect import pixels_per_metre
from tracker.detectors import create_detector
from tracker.detectors.oracle import OracleParams
from tracker.eval import read_ground_truth
from tracker.methods import ParamError

from _synthetic_run import make_camera

W, H = 640, 480
N_FRAMES = 300
BOX_W, BOX_H = 40.0, 24.0


def _box(x, y):
    return [x - 0.5, y - 0.5, x + BOX_W - 0.5, y + BOX_H - 0.5]


@pytest.fixture(scope="module")
def grid_run(tmp_path_factory) -> Path:
    """A hand-made ground truth (no video: the oracle reads none): per frame 6 isolated
    vehicles and 4 isolated pairs of touching vehicles (one box's right edge on the other's
    left edge), all far from the image border, jittered per frame."""
    run = tmp_path_factory.mktemp("grid")
    (run / "camera.json").write_text(json.dumps(make_camera(W, H).to_json_dict(fps=10.0)))
    rng = np.random.default_rng(7)
    lines = []
    for k in range(N_FRAMES):
        vehicles = []
        jx, jy = rng.integers(0, 10, 2)
        for i in range(6):  # isolated, 100 px apart
            vehicles.append(_box(60 + 90 * i + jx, 60 + jy))
        for p in range(4):  # touching pairs
            x, y = 60 + 140 * p + jx, 260 + jy
            vehicles.append(_box(x, y))
            vehicles.append(_box(x + BOX_W, y))
        lines.append(json.dumps({"frame": k, "vehicles": [
            {"id": j + 1, "bbox_visible": b, "bbox_amodal": b, "occlusion": "normal", "visible_fraction": 1.0}
            for j, b in enumerate(vehicles)]}))
    (run / "ground_truth.jsonl").write_text("\n".join(lines) + "\n")
    return run


def oracle_frames(run, **params):
    cam = Camera.load(run / "camera.json")
    det = create_detector("oracle", cam, 10.0, {k: str(v) for k, v in params.items()}, run_dir=run)
    return [det.detect(k, None) for k in range(det.n_frames())]


def as_set(boxes):
    return {tuple(np.round(b, 6)) for b in np.asarray(boxes).reshape(-1, 4)}


def test_zero_noise_is_bbox_visible(passing_run):
    gt = read_ground_truth(passing_run)
    frames = oracle_frames(passing_run)
    assert len(frames) == len(gt)
    n = 0
    for g, fd in zip(gt.frames, frames):
        vis = g.bbox_visible[np.all(np.isfinite(g.bbox_visible), axis=1)]
        assert as_set(fd.bbox_px) == as_set(vis) and len(fd) == len(vis)
        assert sorted(i for ids in fd.gt_ids for i in ids) == sorted(g.ids[np.all(np.isfinite(g.bbox_visible), 1)])
        assert not fd.fragment.any() and np.all(fd.score == 1)
        n += len(vis)
    assert n > 40  # the run has visible vehicles to compare


def test_same_seed_same_detections_other_seed_others(grid_run):
    kw = dict(position_noise=0.05, scale_noise=0.05, miss=0.1, fp=0.3, merge=0.5, fragment=0.1)
    a, b = oracle_frames(grid_run, seed=3, **kw), oracle_frames(grid_run, seed=3, **kw)
    c = oracle_frames(grid_run, seed=4, **kw)
    assert all(np.array_equal(x.bbox_px, y.bbox_px) and x.gt_ids == y.gt_ids for x, y in zip(a, b))
    assert not all(x.bbox_px.shape == y.bbox_px.shape and np.allclose(x.bbox_px, y.bbox_px) for x, y in zip(a, c))


def _gt_boxes(run):
    return [g.bbox_visible for g in read_ground_truth(run).frames]


def test_miss_rate_and_more_misses_drop_a_superset(grid_run):
    gt = _gt_boxes(grid_run)
    low, high = oracle_frames(grid_run, miss=0.1, seed=1), oracle_frames(grid_run, miss=0.3, seed=1)
    for p, frames in ((0.1, low), (0.3, high)):
        missed = sum(len(as_set(g) - as_set(f.bbox_px)) for g, f in zip(gt, frames))
        total = sum(len(g) for g in gt)
        assert abs(missed / total - p) < 0.02, (p, missed / total)
    # the same draws: every box missed at 0.1 is missed at 0.3
    assert all(as_set(h.bbox_px) <= as_set(lo.bbox_px) for lo, h in zip(low, high))


def test_false_positive_rate_size_and_placement(grid_run):
    gt = _gt_boxes(grid_run)
    frames = oracle_frames(grid_run, fp=0.5, seed=2)
    extra = [as_set(f.bbox_px) - as_set(g) for g, f in zip(gt, frames)]
    assert all(as_set(g) <= as_set(f.bbox_px) for g, f in zip(gt, frames))  # nothing else changes
    rate = np.mean([len(e) for e in extra])
    assert abs(rate - 0.5) < 0.1, rate
    fp = np.array([b for e in extra for b in e])
    assert np.all(fp[:, :2] >= -0.5) and np.all(fp[:, 2] <= W - 0.5) and np.all(fp[:, 3] <= H - 0.5)
    w, h = fp[:, 2] - fp[:, 0], fp[:, 3] - fp[:, 1]
    # plausible: a vehicle's box (aspect kept) rescaled by the road's image scale to a foot row
    # between the ground truth's lowest and highest
    assert np.allclose(w / h, BOX_W / BOX_H)
    feet = np.concatenate([g[:, 3] for g in gt])
    assert np.all((fp[:, 3] >= feet.min() - 1) & (fp[:, 3] <= feet.max() + 1))
    ppm = pixels_per_metre(make_camera(W, H), np.arange(int(feet.min()), int(feet.max()) + 2, dtype=float))
    lo, hi = ppm.min() / ppm.max(), ppm.max() / ppm.min()
    assert np.all((w >= BOX_W * lo * 0.99) & (w <= BOX_W * hi * 1.01))
    assert w.max() / w.min() > 1.5  # sizes do follow the row
    assert sum(1 for f in frames for ids in f.gt_ids if ids == ()) == len(fp)


def test_merge_rate_only_touching_pairs(grid_run):
    gt = _gt_boxes(grid_run)
    frames = oracle_frames(grid_run, merge=0.4, seed=5)
    merged = pairs = 0
    for g, f in zip(gt, frames):
        dets = as_set(f.bbox_px)
        assert as_set(g[:6]) <= dets  # isolated vehicles never merge
        for a, b in zip(g[6::2], g[7::2]):
            union = (a[0], a[1], b[2], b[3])
            pairs += 1
            if tuple(np.round(union, 6)) in dets:
                merged += 1
                assert not as_set([a, b]) & dets
            else:
                assert as_set([a, b]) <= dets
    assert abs(merged / pairs - 0.4) < 0.04, merged / pairs
    assert any(len(ids) == 2 for f in frames for ids in f.gt_ids)


def test_fragment_rate_two_halves_of_the_box(grid_run):
    gt = _gt_boxes(grid_run)
    frames = oracle_frames(grid_run, fragment=0.3, seed=6)
    split = total = 0
    for g, f in zip(gt, frames):
        frag = f.bbox_px[f.fragment]
        for box in g:
            total += 1
            inside = frag[np.all(np.abs(frag[:, [1, 3]] - box[[1, 3]]) < 1e-9, axis=1)
                          & (frag[:, 0] >= box[0] - 1e-9) & (frag[:, 2] <= box[2] + 1e-9)]
            if len(inside):
                split += 1
                assert len(inside) == 2  # split across its longer side (width), at a cut in [0.35, 0.65]
                a, b = inside[np.argsort(inside[:, 0])]
                assert a[0] == box[0] and b[2] == box[2] and a[2] == pytest.approx(b[0])
                assert 0.35 <= (a[2] - a[0]) / (box[2] - box[0]) <= 0.65
    assert abs(split / total - 0.3) < 0.03, split / total


def test_position_and_scale_noise_are_fractions_of_the_box(grid_run):
    gt = _gt_boxes(grid_run)
    frames = oracle_frames(grid_run, position_noise=0.1, scale_noise=0.2, seed=8)
    rel_dx, rel_w = [], []
    for g, f in zip(gt, frames):
        assert len(f) == len(g)
        # detections are sorted by x1; match each to its ground-truth box by nearest centre
        c_g = (g[:, :2] + g[:, 2:]) / 2
        c_d = (f.bbox_px[:, :2] + f.bbox_px[:, 2:]) / 2
        j = np.argmin(np.linalg.norm(c_g[:, None] - c_d[None], axis=2), axis=1)
        d = f.bbox_px[j]
        rel_dx.append((c_d[j, 0] - c_g[:, 0]) / BOX_W)
        rel_w.append((d[:, 2] - d[:, 0]) / BOX_W - 1)
    assert np.std(np.concatenate(rel_dx)) == pytest.approx(0.1, rel=0.1)
    assert np.std(np.concatenate(rel_w)) == pytest.approx(0.2, rel=0.1)


@pytest.mark.parametrize("field, value", [("miss", 1.5), ("merge", -0.1), ("fp", -1), ("position_noise", float("nan")),
                                          ("seed", -3)])
def test_bad_oracle_parameters_name_the_field(field, value):
    with pytest.raises(ValueError, match=f"oracle '{field}'"):
        OracleParams(**{field: value})


def test_detect_cli_oracle_says_it_reads_the_ground_truth(passing_run, tmp_path, capsys):
    out = tmp_path / "dets"
    assert main(["detect", str(passing_run), "--detector", "oracle", "--noise", "0.05", "--miss", "0.1", "--fp", "0.2",
                 "--merge", "0.5", "--fragment", "0.05", "--seed", "9", "-o", str(out)]) == 0
    assert "GROUND TRUTH" in capsys.readouterr().out
    info = json.loads((out / "detect.json").read_text())
    assert info["uses_ground_truth"] is True and "ground truth" in info["note"]
    assert info["parameters"]["seed"] == 9 and info["parameters"]["position_noise"] == 0.05
    manifest = json.loads((out / "manifest.json").read_text())
    assert set(manifest["outputs"]) == {"tracker-detections"}
    assert sorted(manifest["outputs"]["tracker-detections"]["files"]) == ["det.txt", "detect.json", "detections.jsonl"]
    with pytest.raises(SystemExit):
        main(["detect", "--help"])
    assert "EVALUATION TOOL" in capsys.readouterr().out


def test_oracle_flags_need_the_oracle_and_its_ground_truth(passing_run, tmp_path, capsys):
    assert main(["detect", str(passing_run), "--miss", "0.1", "-o", str(tmp_path / "d")]) == 2
    assert "--miss: an oracle parameter" in capsys.readouterr().err
    run = tmp_path / "run"
    run.mkdir()
    (run / "camera.json").write_text((passing_run / "camera.json").read_text())
    assert main(["detect", str(run), "--detector", "oracle", "-o", str(tmp_path / "d")]) == 2
    assert "ground_truth.jsonl" in capsys.readouterr().err
    assert main(["detect", str(passing_run), "--detector", "oracle", "--miss", "2", "-o", str(tmp_path / "d")]) == 2
    assert "'miss'" in capsys.readouterr().err
    assert not (tmp_path / "d").exists()
