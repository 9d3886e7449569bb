"""Kernels of KCMK tracking: polygons, the roof profile, HSV histograms, K-L similarity, eq. 1."""
import math

import cv2
import numpy as np
import pytest

from synth.vehicle import KERNELS
from tracker.methods.kcmk3d.kernels import (KernelParams, face_areas_px2, face_polygons, hsv_bin_image, inside_polygons,
                                            kernel_cost, kernel_histograms, kl_similarity, roof_profile,
                                            sample_grid)

SQUARE = np.array([[10.0, 10.0], [30.0, 10.0], [30.0, 30.0], [10.0, 30.0]])
# an L-shaped hexagon (non-convex): the square minus its top-right quarter
ELL = np.array([[0.0, 0.0], [20.0, 0.0], [20.0, 10.0], [10.0, 10.0], [10.0, 20.0], [0.0, 20.0]])


def test_face_polygons_follow_the_kernel_table_and_pad_with_the_last_vertex():
    uv = np.arange(32, dtype=float).reshape(16, 2)
    P = face_polygons(uv)
    assert P.shape == (11, 6, 2)
    for k, face in enumerate(KERNELS):
        np.testing.assert_array_equal(P[k, :len(face)], uv[list(face)])
        np.testing.assert_array_equal(P[k, len(face):], np.repeat(uv[[face[-1]]], 6 - len(face), axis=0))


def test_face_areas_are_the_projected_polygons_areas():
    uv = np.random.default_rng(3).uniform(0, 100, (2, 16, 2))
    A = face_areas_px2(uv)
    assert A.shape == (2, 11)
    for b in range(2):
        for k, face in enumerate(KERNELS):
            expected = abs(cv2.contourArea(uv[b, list(face)].astype(np.float32), oriented=True))
            assert A[b, k] == pytest.approx(expected, rel=1e-4, abs=1e-2)  # cv2 sums in float32
    sq = np.zeros((16, 2))
    sq[list(KERNELS[0])[:4]] = SQUARE  # a 20 px square face
    assert face_areas_px2(sq)[0] == pytest.approx(400.0)


@pytest.mark.parametrize("pt, inside", [
    ((20, 20), True),  # centre
    ((11, 29), True),  # near a corner, inside
    ((9, 20), False),  # left of it
    ((31, 20), False),  # right of it
    ((20, 31), False),  # below
])
def test_inside_a_square(pt, inside):
    assert inside_polygons(SQUARE, np.array([pt], float))[0] == inside


@pytest.mark.parametrize("pt, inside", [
    ((5, 5), True), ((15, 5), True), ((5, 15), True),
    ((15, 15), False),  # the notch of the L
    ((25, 5), False),
])
def test_inside_a_non_convex_hexagon(pt, inside):
    assert inside_polygons(ELL, np.array([pt], float))[0] == inside


def test_padding_a_polygon_changes_neither_inside_nor_roof():
    pts = np.array([[u, v] for u in range(0, 40, 3) for v in range(0, 40, 3)], float)
    padded = np.vstack([SQUARE, SQUARE[[-1, -1]]])
    np.testing.assert_array_equal(inside_polygons(SQUARE, pts), inside_polygons(padded, pts))
    np.testing.assert_allclose(roof_profile(SQUARE, pts), roof_profile(padded, pts))


def test_roof_profile_rises_linearly_from_the_boundary_to_the_ridge():
    pts = np.array([[20.0, 20.0], [12.0, 20.0], [20.0, 11.0], [15.0, 15.0], [5.0, 5.0]])
    k = roof_profile(SQUARE, pts)
    # distance to the boundary / 10 (the centre is 10 px from every edge)
    np.testing.assert_allclose(k, [1.0, 0.2, 0.1, 0.5, 0.0])


def test_sample_grid_keeps_to_the_budget_and_the_image():
    polys = np.array([[[-50.0, -50.0], [500.0, -50.0], [500.0, 300.0], [-50.0, 300.0]]])
    pts, area = sample_grid(polys, np.array([True]), 320, 240, 1000)
    assert len(pts) <= 1000
    assert pts.min() >= 0 and pts[:, 0].max() <= 319 and pts[:, 1].max() <= 239
    s = math.isqrt(int(area))
    assert s * s == area and s == math.ceil(math.sqrt(320 * 240 / 1000))


def test_hsv_bins_of_pure_colours():
    img = np.zeros((1, 3, 3), np.uint8)
    img[0, 0] = (0, 0, 255)  # red: H 0, S 255, V 255
    img[0, 1] = (255, 255, 255)  # white: S 0, V 255
    img[0, 2] = (0, 0, 0)  # black
    b = hsv_bin_image(img, 8)
    assert b[0, 0] == (0 * 8 + 7) * 8 + 7
    assert b[0, 1] == (0 * 8 + 0) * 8 + 7
    assert b[0, 2] == 0


def _two_colour_frame():
    img = np.zeros((60, 80, 3), np.uint8)
    img[:, :40] = (0, 0, 200)  # left half red
    img[:, 40:] = (200, 0, 0)  # right half blue
    return img


def test_histograms_see_the_colour_inside_each_kernel_and_nothing_for_hidden_ones():
    img = _two_colour_frame()
    bins = hsv_bin_image(img)
    left = np.array([[5.0, 5.0], [35.0, 5.0], [35.0, 55.0], [5.0, 55.0]])
    right = left + [40.0, 0.0]
    polys = np.stack([left, right, left])[None]  # B = 1, F = 3
    active = np.array([[True, True, False]])
    q, has = kernel_histograms(bins, polys, active, KernelParams(max_samples=10_000, joint=True))
    assert has.tolist() == [[True, True, False]]
    red_bin = int(bins[0, 0])
    blue_bin = int(bins[0, 79])
    assert q[0, 0, red_bin] > 0.9 and q[0, 1, blue_bin] > 0.9
    np.testing.assert_allclose(q.sum(-1), 1.0)
    np.testing.assert_allclose(q[0, 2], 1.0 / q.shape[-1])  # hidden: uniform, not measured


def test_batched_histograms_equal_one_candidate_at_a_time():
    rng = np.random.default_rng(4)
    img = rng.integers(0, 256, (80, 100, 3), dtype=np.uint8)
    bins = hsv_bin_image(img)
    base = np.array([[20.0, 20.0], [60.0, 25.0], [55.0, 60.0], [18.0, 50.0]])
    polys = np.stack([np.stack([base + d, base + d + [5, 3]]) for d in ([0, 0], [3, -2], [-4, 6])])
    active = np.array([[True, True], [True, False], [True, True]])
    params = KernelParams(max_samples=100_000)  # stride 1 for every call
    q, has = kernel_histograms(bins, polys, active, params)
    for b in range(3):
        q1, h1 = kernel_histograms(bins, polys[b:b + 1], active[b:b + 1], params)
        np.testing.assert_allclose(q[b], q1[0], rtol=1e-6)
        assert (has[b] == h1[0]).all()


def test_rasterised_weights_agree_with_the_numpy_roof_profile():
    rng = np.random.default_rng(7)
    img = rng.integers(0, 256, (120, 160, 3), dtype=np.uint8)
    bins = hsv_bin_image(img)
    quad = np.array([[20.3, 15.2], [110.7, 30.1], [100.2, 95.8], [25.5, 80.4]])
    hexa = ELL * 3 + [40.2, 10.7]
    polys = np.stack([np.vstack([quad, quad[[-1, -1]]]), hexa])[None]
    q, _ = kernel_histograms(bins, polys, np.ones((1, 2), bool), KernelParams(max_samples=100_000, joint=True))
    uu, vv = np.meshgrid(np.arange(160), np.arange(120))
    pts = np.column_stack([uu.ravel(), vv.ravel()]).astype(float)
    k = roof_profile(polys[0], pts)  # (2, P) the numpy twin
    tv = []
    for f in range(2):
        h = np.bincount(bins.ravel(), weights=k[f], minlength=512) + KernelParams().tiny
        h /= h.sum()
        tv.append(0.5 * np.abs(h - q[0, f]).sum())  # total variation between the two weightings
    # the quad: rasterisation only; the L: the numpy twin's edge-line distance overstates the
    # roof near the notch, the distance transform does not
    assert tv[0] < 0.05 and tv[1] < 0.1, tv


def test_roof_weights_do_not_depend_on_where_the_heap_puts_them():
    """The same polygons give bit-identical weights whatever the memory layout of the moment:
    OpenCV's precise distance transform differs in the last bits with its output buffer's
    alignment, which made kcmk3d's runs differ from one another (kernels._tile_weights writes
    into a 64-byte-aligned buffer)."""
    from tracker.methods.kcmk3d.kernels import _tile_weights
    rng = np.random.default_rng(3)
    # one candidate × 6 faces of jittered quads, tiles of 36 × 51 samples (a car at 640×480): a
    # 48 kB transform, from the heap (not page-aligned mmap), so its alignment moves with the heap
    base = np.array([[2.0, 3.0], [45.0, 5.0], [48.0, 30.0], [4.0, 33.0]])
    polys = base[None, None] + rng.normal(0, 1.5, (1, 6, 4, 2)) + 100.0
    active = np.ones((1, 6), bool)
    outs, hold = set(), []
    for k in range(64):
        hold.append(np.empty(48_000 + 8 * int(rng.integers(0, 8)), np.uint8))  # move the allocator on
        outs.add(_tile_weights(polys, active, np.array([100.0, 100.0]), 1, (36, 51)).tobytes())
        if k % 3 == 0:
            hold.pop(0)
    assert len(outs) == 1


def test_kl_similarity_is_one_for_equal_histograms_and_falls_with_the_distance():
    q = np.array([0.5, 0.5])
    p = np.array([0.9, 0.1])
    assert kl_similarity(q, q) == pytest.approx(1.0)
    d = 0.5 * math.log(0.5 / 0.9) + 0.5 * math.log(0.5 / 0.1)
    assert kl_similarity(q, p) == pytest.approx(1.0 / (1.0 + d))


def test_similarity_of_a_shifted_kernel_falls():
    img = _two_colour_frame()
    bins = hsv_bin_image(img)
    left = np.array([[5.0, 5.0], [35.0, 5.0], [35.0, 55.0], [5.0, 55.0]])
    polys = np.stack([left, left + [10, 0], left + [25, 0]])[:, None]  # 3 candidates, 1 face
    q, _ = kernel_histograms(bins, polys, np.ones((3, 1), bool), KernelParams(max_samples=10_000))
    s = kl_similarity(q[0], q)
    assert s[0, 0] == pytest.approx(1.0) and 1.0 > s[1, 0] > s[2, 0]


def test_eq1_cost_by_hand():
    simi = np.array([1.0, 0.5, 0.9])
    active = np.array([True, True, False])
    J, w = kernel_cost(simi, active)
    # γ = K_v / Σ simi = 2 / 1.5;  w = γ simi;  J = Σ w (1 − simi)
    np.testing.assert_allclose(w, [2 / 1.5, 1 / 1.5, 0.0])
    assert J == pytest.approx((1 / 1.5) * 0.5)
    assert w[active].sum() == pytest.approx(active.sum())


def test_eq1_cost_without_active_kernels_is_zero_and_finite():
    J, w = kernel_cost(np.zeros((2, 3)), np.zeros((2, 3), bool))
    assert np.all(J == 0) and np.all(w == 0)


def test_params_are_checked():
    with pytest.raises(ValueError, match="bins"):
        KernelParams(bins=1)
    with pytest.raises(ValueError, match="tiny"):
        KernelParams(tiny=0)


def test_hsv_bins_agree_with_opencv_hsv():
    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, (10, 10, 3), dtype=np.uint8)
    hsv = cv2.cvtColor(img, cv2.COLOR_BGR2HSV).astype(int)
    b = hsv_bin_image(img, 4)
    assert np.array_equal(b // 16, np.minimum(hsv[..., 0] * 4 // 180, 3))
    assert np.array_equal(b % 4, hsv[..., 2] * 4 // 256)


def test_channel_histograms_are_the_marginals_of_the_joint_one():
    rng = np.random.default_rng(3)
    img = rng.integers(0, 256, (60, 80, 3), dtype=np.uint8)
    bins = hsv_bin_image(img)
    polys = np.array([[[[5.0, 5.0], [70.0, 8.0], [60.0, 50.0], [8.0, 45.0]]]])
    kj = KernelParams(max_samples=100_000, joint=True, tiny=1e-12)
    km = KernelParams(max_samples=100_000, tiny=1e-12)
    qj, _ = kernel_histograms(bins, polys, np.ones((1, 1), bool), kj)
    qm, _ = kernel_histograms(bins, polys, np.ones((1, 1), bool), km)
    J = qj[0, 0].reshape(8, 8, 8)
    assert qm.shape[-1] == 24 == km.n_cells
    np.testing.assert_allclose(qm[0, 0], np.concatenate([J.sum((1, 2)), J.sum((0, 2)), J.sum((0, 1))]) / 3, atol=1e-9)


@pytest.mark.parametrize("bins", [2, 8, 13, 32])
def test_the_compiled_bins_are_the_numpy_ones(bins):
    # hsv_bin_image's compiled pass against the numpy integer steps it replaces
    import cv2

    from tracker.methods.kcmk3d.kernels import hsv_bin_image

    img = np.random.default_rng(bins).integers(0, 256, (60, 90, 3), dtype=np.uint8)
    hsv = cv2.cvtColor(img, cv2.COLOR_BGR2HSV).astype(np.int32)
    h = np.minimum(hsv[..., 0] * bins // 180, bins - 1)
    ref = (h * bins + hsv[..., 1] * bins // 256) * bins + hsv[..., 2] * bins // 256
    out = hsv_bin_image(img, bins)
    assert out.dtype == ref.dtype and np.array_equal(out, ref)
