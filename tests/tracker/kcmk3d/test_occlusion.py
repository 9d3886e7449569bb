"""Occlusion justification: eq. 4 and eq. 5 on hand-made inputs, the vertices another
vehicle's model hides, and the reported state from the silhouettes."""
import warnings

import numpy as np
import pytest

from synth.camera import Camera
from synth.vehicle import KERNELS, Pose, preset, vertices_world
from tracker.methods.kcmk3d.geometry import face_visibility
from tracker.methods.kcmk3d.lifecycle import silhouette_mask
from tracker.methods.kcmk3d.occlusion import (NORMAL, PARTIAL, TOTAL, OcclusionParams, average_similarity,
                                              hidden_by_others, hidden_fractions, justify, measured_similarity,
                                              rays_blocked, report_base, silhouette_states)

# α1 = 0.6, α2 = 0.2, β1 = 3, β2 = 5 (the paper's)
CASES = [
    # (avg.simi, N_v, state)  — one comment per case
    (0.90, 0, NORMAL),  # similar, nothing hidden
    (0.61, 2, NORMAL),  # just above α1, N_v just below β1
    (0.60, 0, PARTIAL),  # avg.simi = α1: α1 ≥ avg.simi > α2
    (0.90, 3, PARTIAL),  # N_v = β1
    (0.90, 4, PARTIAL),  # β1 ≤ N_v < β2
    (0.21, 0, PARTIAL),  # just above α2
    (0.20, 0, TOTAL),  # avg.simi = α2
    (0.05, 0, TOTAL),  # dissimilar
    (0.90, 5, TOTAL),  # N_v = β2
    (0.95, 16, TOTAL),  # every vertex hidden
    (0.40, 5, TOTAL),  # partial by similarity, total by N_v: total wins
    (0.10, 4, TOTAL),  # total by similarity, partial by N_v: total wins
    (0.40, 2, PARTIAL),  # partial by similarity only
]


@pytest.mark.parametrize("avg, n_v, state", CASES)
def test_eq5_by_hand(avg, n_v, state):
    assert justify(avg, n_v) == state


def test_eq5_vectorised_equals_the_cases():
    a, n, s = map(np.array, zip(*CASES))
    np.testing.assert_array_equal(justify(a, n), s)


def test_eq5_with_other_thresholds():
    p = OcclusionParams(alpha1=0.8, alpha2=0.5, beta1=1, beta2=2)
    np.testing.assert_array_equal(justify([0.85, 0.8, 0.5, 0.85, 0.85], [0, 0, 0, 1, 2], p),
                                  [NORMAL, PARTIAL, TOTAL, PARTIAL, TOTAL])


def test_eq4_average_over_the_visible_kernels_only():
    simi = np.array([[0.9, 0.3, 0.6, 0.0], [0.5, 0.5, 0.5, 0.5]])
    vis = np.array([[True, True, False, False], [False, False, False, False]])
    np.testing.assert_allclose(average_similarity(simi, vis), [0.6, 0.0])
    assert justify(average_similarity(simi, vis)[1], 0) == TOTAL  # no visible kernel


@pytest.mark.parametrize("n_v, state", [(0, NORMAL), (2, NORMAL), (3, PARTIAL), (4, PARTIAL), (5, TOTAL)])
def test_eq5_without_a_measured_similarity_reads_n_v_alone(n_v, state):
    assert justify(np.nan, n_v) == state


def test_eq4_counts_only_the_kernels_large_enough_to_measure():
    p = OcclusionParams(min_kernel_px2=20.0)
    simi = np.array([[0.9, 0.3, 0.5], [0.3, 0.4, 0.9], [0.3, 0.4, 0.9]])
    vis = np.array([[True, True, True], [True, True, False], [False, False, False]])
    area = np.array([[50.0, 5.0, 20.0], [19.9, 3.0, 100.0], [50.0, 50.0, 50.0]])
    a = measured_similarity(simi, vis, area, p)
    # row 0: kernels 0 and 2 (≥ 20 px²): (0.9 + 0.5) / 2; row 1: visible, none large enough: NaN;
    # row 2: nothing visible: 0 (total)
    np.testing.assert_allclose(a[[0, 2]], [0.7, 0.0])
    assert np.isnan(a[1])
    np.testing.assert_array_equal(justify(a, [0, 0, 0], p), [NORMAL, NORMAL, TOTAL])
    # the paper's eq. 4 (every visible kernel): row 1 is 0.35, partial
    paper = measured_similarity(simi, vis, area, OcclusionParams(min_kernel_px2=0.0))
    np.testing.assert_allclose(paper, [1.7 / 3, 0.35, 0.0])
    np.testing.assert_array_equal(justify(paper, [0, 0, 0]), [PARTIAL, PARTIAL, TOTAL])


def test_min_kernel_area_is_checked():
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="min_kernel_px2"):
            OcclusionParams(min_kernel_px2=bad)


def test_thresholds_are_checked():
    with pytest.raises(ValueError, match="alpha"):
        OcclusionParams(alpha1=0.2, alpha2=0.6)
    with pytest.raises(ValueError, match="beta"):
        OcclusionParams(beta1=5, beta2=3)


CAMERA = Camera.look_at([0.0, -25.0, 8.0], [0.0, 0.0, 0.0], 640, 480, hfov_deg=60.0)


def _model(x, y, yaw=0.0, kind="sedan"):
    shape = preset(kind)
    V = vertices_world(shape, Pose(x, y, yaw))
    vis = face_visibility(CAMERA, shape.as_array(), np.array([x, y, yaw]))[0]
    return V, vis


def test_a_vehicle_behind_another_has_its_vertices_hidden_and_the_front_one_none():
    V_far, vis_far = _model(0.5, 4.0)  # farther from the camera, behind a van
    V_van, vis_van = _model(0.0, 0.0, kind="van")
    hidden, occluded = hidden_by_others(CAMERA, V_far, vis_far, V_van[None])
    assert hidden.sum() >= 5 and occluded.any()
    own = set(v for k in np.flatnonzero(vis_far) for v in KERNELS[k])
    assert set(np.flatnonzero(hidden)) <= own  # only visible vertices count
    hidden_front, occ_front = hidden_by_others(CAMERA, V_van, vis_van, V_far[None])
    assert hidden_front.sum() == 0 and not occ_front.any()


def test_side_by_side_vehicles_hide_nothing():
    V_a, vis_a = _model(-4.0, 0.0)
    V_b, _ = _model(4.0, 0.0)
    hidden, occluded = hidden_by_others(CAMERA, V_a, vis_a, V_b[None])
    assert hidden.sum() == 0 and not occluded.any()
    hidden0, _ = hidden_by_others(CAMERA, V_a, vis_a, np.zeros((0, 16, 3)))
    assert hidden0.sum() == 0


def test_a_point_beyond_a_face_is_blocked_and_one_before_it_is_not():
    V_van, _ = _model(0.0, 0.0, kind="van")
    C = CAMERA.center_world
    centre = V_van.mean(axis=0)
    behind = C + 1.5 * (centre - C)  # on the same sight line, past the van
    before = C + 0.5 * (centre - C)  # between camera and van
    pts = np.stack([behind, before])
    xc = CAMERA.world_to_camera(np.concatenate([pts, V_van]))
    xy = xc[:, :2] / xc[:, 2:3]
    np.testing.assert_array_equal(rays_blocked(C, pts, xy[:2], V_van[None], xy[2:][None]), [True, False])


def test_scene_occlusion_follows_the_foreground_under_the_model():
    from tracker.methods.kcmk3d.occlusion import scene_occlusion
    P = OcclusionParams(hidden_cover=0.05, cover_drop=0.7, cover_rate=0.2)
    states = np.array([NORMAL, NORMAL, NORMAL, NORMAL, PARTIAL, NORMAL])
    cover = np.array([0.75, 0.40, 0.02, 0.02, 0.50, 0.60])
    ref = np.array([0.80, 0.80, 0.80, 0.80, 0.80, np.nan])
    watched = np.array([True, True, True, False, True, True])
    s, coast, r = scene_occlusion(states, cover, ref, watched, P)
    # in view; a drop below 0.7 c_ref: partial, coasting; below c_hidden: total; not watched: eq. 5 alone
    assert s.tolist() == [NORMAL, PARTIAL, TOTAL, NORMAL, PARTIAL, NORMAL]
    assert coast.tolist() == [False, True, True, False, True, False]
    # c_ref ← (1 − λ) c_ref + λ c where in view and not total; the first normal frame sets it
    np.testing.assert_allclose(r, [0.79, 0.72, 0.80, 0.80, 0.74, 0.60])


def test_scene_occlusion_is_off_at_zero_and_validated():
    from tracker.methods.kcmk3d.occlusion import scene_occlusion
    s, coast, _ = scene_occlusion(np.array([NORMAL]), np.array([0.0]), np.array([0.8]), np.array([True]),
                                  OcclusionParams(hidden_cover=0.0, cover_drop=0.0))
    assert s.tolist() == [NORMAL] and not coast.any()
    with pytest.raises(ValueError, match="cover_drop"):
        OcclusionParams(cover_drop=1.5)


def test_a_whole_blob_beside_the_model_vetoes_the_scene_rule():
    # the model slid off a vehicle in full view: its box has little foreground, but the vehicle's whole
    # blob touches it — eq. 5 alone; the reference still follows the cover
    from tracker.methods.kcmk3d.occlusion import scene_occlusion
    s, coast, r = scene_occlusion(np.array([NORMAL, NORMAL]), np.array([0.02, 0.3]), np.array([0.8, 0.8]),
                                  np.array([True, True]), OcclusionParams(), whole_blob=np.array([True, True]))
    assert s.tolist() == [NORMAL, NORMAL] and not coast.any()
    np.testing.assert_allclose(r, [0.644, 0.7])


def test_scene_watch_needs_motion_a_model_in_view_and_no_whole_blob():
    from tracker.methods.kcmk3d.evidence import scene_watch
    boxes = np.array([[100, 100, 140, 120], [100, 100, 140, 120], [0, 100, 40, 120], [100, 100, 140, 120],
                      [100, 100, 140, 120]], float)
    speed = np.array([10.0, 1.0, 10.0, 10.0, 10.0])
    hidden = np.array([False, False, False, True, False])
    blobs = np.array([[300, 100, 340, 120], [130, 100, 170, 121], [95, 100, 125, 115]], float)
    watched, whole = scene_watch(boxes, blobs, speed, hidden, 320, 240, 3.0, 0.7)
    assert watched.tolist() == [True, False, False, False, True]  # slow, at the border, hidden by a model
    # the 40 × 21 px blob touches every box but the one at the border; the 30 × 15 px one is < 0.7 of a box
    assert whole.tolist() == [True, True, False, True, True]
    watched, whole = scene_watch(boxes, blobs[2:], speed, hidden, 320, 240, 3.0, 0.7)
    assert not whole.any()


def _pair(*models):
    """(M, 12) shapes and (M, 3) poses of (x, y, kind) models."""
    return (np.array([preset(k).as_array() for _, _, k in models]),
            np.array([[x, y, 0.0] for x, y, _ in models]))


def test_the_hidden_fraction_is_the_share_of_the_silhouette_under_the_models_in_front():
    shapes, poses = _pair((0.5, 4.0, "sedan"), (0.0, 0.0, "van"))  # the sedan behind the van
    h = hidden_fractions(CAMERA, shapes, poses)
    # the same on whole-frame masks, another path: |S_sedan ∩ S_van| / |S_sedan|
    sil = [silhouette_mask(CAMERA, shapes[i], poses[i]) for i in range(2)]
    want = (sil[0] & sil[1]).sum() / sil[0].sum()
    assert 0.15 < want < 0.97, want  # partly hidden
    assert h[0] == pytest.approx(want, abs=1e-12) and h[1] == 0.0  # nothing is in front of the van
    assert silhouette_states(h).tolist() == [PARTIAL, NORMAL]


def test_a_model_wholly_behind_a_truck_is_totally_hidden_and_apart_ones_are_not():
    shapes, poses = _pair((0.0, 8.0, "hatchback"), (0.0, 0.0, "truck"), (-9.0, 0.0, "sedan"))
    h = hidden_fractions(CAMERA, shapes, poses)
    assert h[0] >= 0.97 and h[1] == 0.0 and h[2] == 0.0, h
    assert silhouette_states(h).tolist() == [TOTAL, NORMAL, NORMAL]
    assert hidden_fractions(CAMERA, shapes[:1], poses[:1]).tolist() == [0.0]  # alone
    assert hidden_fractions(CAMERA, np.zeros((0, 12)), np.zeros((0, 3))).shape == (0,)


def test_a_model_behind_the_camera_hides_nothing_and_is_hidden_by_nothing():
    # the camera is at (0, -25, 8) looking at the origin: a truck across it has vertices behind it, one
    # at y = -32 has all of them (no vertex projects)
    shapes, poses = _pair((0.0, 4.0, "sedan"), (0.0, -25.0, "truck"), (0.0, -32.0, "truck"), (0.0, 0.0, "van"))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no all-NaN or cast warnings
        h = hidden_fractions(CAMERA, shapes, poses)
    want = hidden_fractions(CAMERA, shapes[[0, 3]], poses[[0, 3]])
    assert h[1] == h[2] == 0.0 and h[[0, 3]].tolist() == want.tolist() and want[0] > 0.15


def test_a_model_the_border_cuts_counts_only_its_pixels_in_the_image():
    # the sedan's silhouette runs off the left border; what the van hides of it is counted in the image
    shapes, poses = _pair((-16.0, 4.0, "sedan"), (-16.5, 0.0, "van"))
    sil = [silhouette_mask(CAMERA, shapes[i], poses[i]) for i in range(2)]
    assert sil[0][:, 0].any(), "the sedan should reach the left border"
    h = hidden_fractions(CAMERA, shapes, poses)
    assert h[0] == pytest.approx((sil[0] & sil[1]).sum() / sil[0].sum(), abs=1e-12)


@pytest.mark.parametrize("h, state", [(0.0, NORMAL), (0.15, NORMAL), (0.1501, PARTIAL), (0.9699, PARTIAL),
                                      (0.97, TOTAL), (1.0, TOTAL)])
def test_silhouette_states_at_their_bounds(h, state):
    assert silhouette_states(np.array([h])).tolist() == [state]
    assert silhouette_states([h], OcclusionParams(partial_hidden=0.5, total_hidden=1.0)).tolist() == \
        [PARTIAL if 0.5 < h < 1.0 else (TOTAL if h == 1.0 else NORMAL)]


def test_the_reported_base_is_total_without_a_similarity_or_eq5_itself():
    a = np.array([0.1, 0.2, 0.5, 0.9, np.nan, 0.9])
    n_v = np.array([0, 0, 0, 0, 0, 6])
    assert report_base(a, n_v).tolist() == [TOTAL, TOTAL, NORMAL, NORMAL, NORMAL, NORMAL]  # N_v: the silhouettes say it
    eq5 = OcclusionParams(report="eq5")
    assert report_base(a, n_v, eq5).tolist() == justify(a, n_v, eq5).tolist() == [TOTAL, TOTAL, PARTIAL, NORMAL,
                                                                                  NORMAL, TOTAL]


def test_report_parameters_are_checked():
    with pytest.raises(ValueError, match="report"):
        OcclusionParams(report="paper")
    with pytest.raises(ValueError, match="partial_hidden"):
        OcclusionParams(partial_hidden=0.9, total_hidden=0.5)
    with pytest.raises(ValueError, match="partial_hidden"):
        OcclusionParams(total_hidden=1.5)
