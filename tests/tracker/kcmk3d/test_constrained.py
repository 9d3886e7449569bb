"""Constrained multiple-kernel tracking: eq. 3's constraints, the projected-gradient step
keeps C(x) = 0, and both forms find a shifted target."""
import math

import numpy as np
import pytest

from tracker.methods.kcmk3d.constrained import (ROOF_KERNEL, ConstrainedParams, constraint_jacobian, constraints,
                                                layout_is_stale, make_layout, projected_step, restore,
                                                tangent_projection, track_kernels_2d, track_pose_3d)
from tracker.methods.kcmk3d.kernels import KernelParams, hsv_bin_image, kernel_histograms, kl_similarity

PARAMS = ConstrainedParams(form="kernel2d")


def _square(cu, cv, r=6.0):
    return np.array([[cu - r, cv - r], [cu + r, cv - r], [cu + r, cv + r], [cu - r, cv + r]])


def _layout(seed=0, K=5):
    rng = np.random.default_rng(seed)
    centres = rng.uniform(20, 120, (K, 2))
    polys = np.stack([_square(*c) for c in centres])
    kernels = np.array([0, ROOF_KERNEL, 4, 7, 8][:K])
    return make_layout(polys, kernels, scale=20.0, heading_rad=0.3)


def test_the_roof_is_the_reference_and_the_constants_are_its_distances_and_angles():
    lay = _layout()
    assert lay.kernels[lay.ref] == ROOF_KERNEL
    d = lay.centres - lay.centres[lay.ref]
    np.testing.assert_allclose(lay.L, np.hypot(d[:, 0], d[:, 1]))
    k = lay.L > 0
    np.testing.assert_allclose(np.tan(lay.phi[k]), d[k, 1] / d[k, 0])


def test_without_the_roof_the_largest_kernel_is_the_reference():
    polys = np.stack([_square(10, 10, 3), _square(50, 10, 9), _square(90, 40, 5)])
    lay = make_layout(polys, np.array([0, 1, 2]), 10.0, 0.0)
    assert lay.ref == 1


def test_constraints_vanish_at_the_layout_and_under_any_translation_only():
    lay = _layout()
    np.testing.assert_allclose(constraints(lay.centres, lay), 0, atol=1e-9)
    np.testing.assert_allclose(constraints(lay.centres + [13.0, -7.5], lay), 0, atol=1e-9)
    # a rotation about the reference breaks the angle rows; a scaling breaks the distance rows
    R = np.array([[math.cos(0.1), -math.sin(0.1)], [math.sin(0.1), math.cos(0.1)]])
    rotated = (lay.centres - lay.centres[lay.ref]) @ R.T + lay.centres[lay.ref]
    assert np.max(np.abs(constraints(rotated, lay).reshape(-1, 2)[:, 1])) > 1
    scaled = 1.1 * (lay.centres - lay.centres[lay.ref]) + lay.centres[lay.ref]
    assert np.max(np.abs(constraints(scaled, lay).reshape(-1, 2)[:, 0])) > 1


def test_constraint_jacobian_matches_finite_differences():
    lay = _layout(1)
    c = lay.centres + np.random.default_rng(2).normal(0, 2, lay.centres.shape)
    Cx = constraint_jacobian(c, lay)
    num = np.zeros_like(Cx)
    h = 1e-6
    for i in range(c.size):
        e = np.zeros(c.size)
        e[i] = h
        num[i] = (constraints(c + e.reshape(-1, 2), lay) - constraints(c - e.reshape(-1, 2), lay)) / (2 * h)
    np.testing.assert_allclose(Cx, num, atol=1e-6)


def test_tangent_projection_is_a_projector_orthogonal_to_the_constraint_gradients():
    lay = _layout(3)
    Cx = constraint_jacobian(lay.centres, lay)
    P = tangent_projection(Cx)
    np.testing.assert_allclose(P @ P, P, atol=1e-10)
    np.testing.assert_allclose(P @ Cx, 0, atol=1e-10)
    assert np.linalg.matrix_rank(P, tol=1e-8) == 2  # only the translation is free


@pytest.mark.parametrize("seed", range(8))
def test_projected_gradient_step_keeps_the_constraints(seed):
    rng = np.random.default_rng(seed)
    lay = _layout(seed, K=int(rng.integers(2, 6)))
    c = lay.centres + rng.uniform(-30, 30, 2)  # a feasible start (translated)
    grad = rng.normal(0, 1, c.shape)
    c_new = projected_step(c, grad, alpha=4.0, layout=lay, params=PARAMS)
    assert np.max(np.abs(constraints(c_new, lay))) <= PARAMS.constraint_tol_px
    # the layout moved as one: every kernel by the same translation, the mean gradient's direction
    move = c_new - c
    np.testing.assert_allclose(move, np.broadcast_to(move[0], move.shape), atol=1e-6)
    np.testing.assert_allclose(move[0], -4.0 * grad.mean(0), atol=1e-6)


def test_gauss_newton_returns_a_perturbed_layout_onto_the_constraints():
    lay = _layout(5)
    c = lay.centres + np.random.default_rng(5).normal(0, 3, lay.centres.shape)
    c_back = restore(c, lay, PARAMS)
    assert np.max(np.abs(constraints(c_back, lay))) <= PARAMS.constraint_tol_px


def test_layout_is_renewed_past_the_scale_and_heading_thresholds():
    lay = _layout()
    assert not layout_is_stale(lay, lay.kernels, 21.0, 0.35, PARAMS)
    assert layout_is_stale(lay, lay.kernels, 23.0, 0.3, PARAMS)  # scale +15 %
    assert layout_is_stale(lay, lay.kernels, 20.0, 0.3 + math.radians(12), PARAMS)
    assert layout_is_stale(lay, lay.kernels[:-1], 20.0, 0.3, PARAMS)  # another set of visible kernels


def _blocks_frame(offset):
    """Three coloured, textured blocks on grey, moved by ``offset`` (u, v) pixels."""
    img = np.full((120, 160, 3), 128, np.uint8)
    colours = [(0, 0, 220), (0, 200, 0), (220, 0, 0)]
    ramp = np.linspace(0.35, 1.0, 24)
    for (cu, cv), col in zip([(40, 40), (80, 60), (120, 50)], colours):
        u, v = cu + offset[0], cv + offset[1]
        # a colour ramp across the block (brightness grows to the right and down): a clear optimum
        shade = np.sqrt(ramp[:, None] * ramp[None, :])[..., None]
        img[v - 12:v + 12, u - 12:u + 12] = (shade * np.array(col)).astype(np.uint8)
    return img


def _score_2d(frame, ref_frame, polys0, kp=KernelParams(max_samples=20_000, joint=True)):
    q, _ = kernel_histograms(hsv_bin_image(ref_frame), polys0[None], np.ones((1, len(polys0)), bool), kp)
    bins = hsv_bin_image(frame)

    def score(polys):
        p, _ = kernel_histograms(bins, polys, np.ones(polys.shape[:2], bool), kp)
        return kl_similarity(q, p)
    return score


def test_kernel2d_form_follows_a_shifted_target_and_stays_feasible():
    polys0 = np.stack([_square(40, 40, 12), _square(80, 60, 12), _square(120, 50, 12)])
    lay = make_layout(polys0, np.array([0, ROOF_KERNEL, 6]), 10.0, 0.0)
    score = _score_2d(_blocks_frame((4, -3)), _blocks_frame((0, 0)), polys0)
    params = ConstrainedParams(form="kernel2d", max_iterations=10, step_px=2.0)
    c, simi = track_kernels_2d(score, lay.centres, lay, params)
    np.testing.assert_allclose(c - lay.centres, np.broadcast_to([4, -3], c.shape), atol=1.0)
    assert np.max(np.abs(constraints(c, lay))) <= params.constraint_tol_px
    assert simi.min() > 0.9


def test_pose3d_form_descends_to_the_optimum_of_a_smooth_score():
    truth = np.array([3.0, -1.0, 0.2])

    def score(poses):  # two kernels, each peaked at the truth
        d = (poses - truth) / [1.0, 1.0, 0.3]
        return np.stack([np.exp(-0.5 * (d ** 2).sum(1)), 1 / (1 + (d ** 2).sum(1))], axis=1)
    x, simi = track_pose_3d(score, np.array([2.6, -0.7, 0.1]), metres_per_px=0.05, half_length_px=40.0,
                            params=ConstrainedParams(max_iterations=40))
    assert np.all(np.abs(x - truth) < [0.08, 0.08, 0.03]), x
    assert simi.min() > 0.95


def test_params_are_checked():
    with pytest.raises(ValueError, match="form"):
        ConstrainedParams(form="3d")
    with pytest.raises(ValueError, match="max_iterations"):
        ConstrainedParams(max_iterations=0)
