"""A track's type (lifecycle.TrackModel's type frames) unbiased by the model's size: the summed FES
prefers bigger presets where the road has straight lines to collect; the type score (mean FES per
rectangle less the silhouette's fraction off the foreground) picks the true preset."""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from synth.camera import Camera
from synth.vehicle import VEHICLE_TYPES, Pose, preset
from tracker.methods.kcmk3d.emna import fit_type
from tracker.methods.kcmk3d.fes import fes_scores, frame_features
from tracker.methods.kcmk3d.lifecycle import Birth, BirthParams, TrackModel, model_boxes, outside_fraction, \
    silhouette_mask, type_score

from _frames import background, camera, draw  # tests/tracker/kcmk3d/_frames.py

BIGGER = {"sedan": ("pickup", "van", "truck", "bus"), "van": ("truck", "bus"), "suv": ("van", "truck", "bus"),
          "minivan": ("van", "truck", "bus")}


def _marked_road(cam: Camera, seed: int) -> np.ndarray:
    """The noise road with four painted lines along it (lane edges either side of the vehicle)."""
    img = background(cam, seed)
    for y_m in (-0.7, -2.9, 0.2, -3.8):
        P = np.stack([np.linspace(-30.0, 60.0, 200), np.full(200, y_m), np.zeros(200)], axis=1)
        uv, z = cam.project(P)
        cv2.polylines(img, [np.round(uv[z > 0.5] * 16).astype(np.int32)], False, (230, 230, 230), 2, cv2.LINE_AA, shift=4)
    return img


def _frames(vehicle_type: str, n: int = 3):
    """``n`` 320×240 frames of a light-grey ``vehicle_type`` on the marked road, its silhouette as the
    foreground, and the true poses."""
    cam = camera(320, 240)
    poses = np.array([[-4.0 + 2.0 * k, -1.8, 0.05 * k] for k in range(n)])
    shape = preset(vehicle_type)
    imgs = [draw(_marked_road(cam, k), cam, shape, Pose(*X), colour=(200, 200, 200)) for k, X in enumerate(poses)]
    masks = [silhouette_mask(cam, shape.as_array(), X) for X in poses]
    return cam, [frame_features(im) for im in imgs], masks, poses


@pytest.mark.parametrize("vehicle_type", ["sedan", "van"])
def test_the_summed_fes_prefers_a_bigger_preset_on_a_marked_road(vehicle_type):
    # the premise: the size bias the type frames must not have (a bigger model's extra rectangles
    # along the painted lines collect support)
    cam, feats, _, poses = _frames(vehicle_type)
    picks = [fit_type([(F, X)], cam, rng=np.random.default_rng(0))[0] for F, X in zip(feats, poses)]
    assert any(p in BIGGER[vehicle_type] for p in picks), picks


@pytest.mark.parametrize("vehicle_type", ["sedan", "van", "suv", "minivan"])
def test_the_type_frames_pick_the_true_preset_on_a_marked_road(vehicle_type):
    cam, feats, masks, poses = _frames(vehicle_type)
    # a birth whose type is still open (all eight presets, none scored), then three type frames
    birth = Birth(poses[0], 4.0, "sedan", {t: 0.0 for t in VEHICLE_TYPES}, 1.0,
                  model_boxes(cam, preset("sedan").as_array(), poses[0][None])[0], fitted=False)
    model = TrackModel(cam, birth, BirthParams(type_frames=3, type_every=1, max_types=len(VEHICLE_TYPES)))
    rng = np.random.default_rng(0)
    for F, fg, X in zip(feats, masks, poses):
        model.observe(F, X, model_boxes(cam, model.shape, X[None])[0], rng, fg)
    assert model.type_frames == 3 and model.vehicle_type == vehicle_type, model.type_scores


def test_the_type_score_is_the_mean_support_less_the_silhouette_off_the_foreground():
    cam, feats, masks, poses = _frames("van", n=1)
    F, fg, X = feats[0], masks[0], poses[0]
    P = preset("van").as_array()
    s, n = fes_scores(F, cam, P, X, with_count=True)
    assert type_score(F, cam, P, X, None, 1.0) == pytest.approx(s[0] / n[0])
    assert outside_fraction(cam, P, X, fg) == 0.0  # its own silhouette
    assert type_score(F, cam, P, X, fg, 1.0) == pytest.approx(s[0] / n[0])
    assert type_score(F, cam, P, X, np.zeros_like(fg), 0.7) == pytest.approx(s[0] / n[0] - 0.7)
    # a bigger preset at the same pose sticks out of the van's foreground
    truck = preset("truck").as_array()
    assert 0.2 < outside_fraction(cam, truck, X, fg) < 1.0


def test_a_bad_outside_weight_is_named():
    with pytest.raises(ValueError, match="type_outside_weight"):
        BirthParams(type_outside_weight=-1.0)
