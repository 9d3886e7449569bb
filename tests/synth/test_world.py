"""The world simulation and the canonical scenarios' geometry (no rendering).

The geometry checks project the model (synth.vehicle) with the scenario's
camera (synth.camera) and assert what each scenario is designed to show:
vehicles in view, occlusions partial or total, plates large enough.
"""
from __future__ import annotations

import math
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

from synth.camera import Camera
from synth.scenario import load_scenario, scenario_from_dict
from synth.vehicle import Pose, plate_corners_world, vertices_world
from synth.world import World, WorldState, occluder_boxes_world, simulate, world_at

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


# -- 2-D geometry helpers (pixels) ----------------------------------------------
def convex_hull(points: np.ndarray) -> np.ndarray:
    """(M, 2) counter-clockwise hull of (N, 2) points (Andrew's monotone chain)."""
    pts = sorted(set(map(tuple, np.round(points, 9))))
    if len(pts) <= 2:
        return np.array(pts)

    def half(seq):
        out = []
        for p in seq:
            # cross((b − a), (p − a)) ≤ 0: not a left turn, drop b
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (p[1] - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (p[0] - out[-2][0])) <= 0:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(reversed(pts))
    return np.array(lower[:-1] + upper[:-1])


def polygon_area(poly: np.ndarray) -> float:
    """Shoelace: A = ½ |Σ (x_i y_{i+1} − x_{i+1} y_i)|."""
    if len(poly) < 3:
        return 0.0
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y)))


def clip_convex(subject: np.ndarray, clip: np.ndarray) -> np.ndarray:
    """Sutherland–Hodgman: ``subject`` ∩ ``clip`` (both convex, clip counter-clockwise)."""
    out = [tuple(p) for p in subject]
    for i in range(len(clip)):
        a, b = clip[i], clip[(i + 1) % len(clip)]
        inp, out = out, []
        if not inp:
            break

        def inside(p):
            return (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) >= 0

        def cut(p, q):
            # intersection of segment pq with the line ab
            d1 = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
            d2 = (b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0])
            t = d1 / (d1 - d2)
            return (p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]))

        for j in range(len(inp)):
            p, q = inp[j], inp[(j + 1) % len(inp)]
            if inside(q):
                if not inside(p):
                    out.append(cut(p, q))
                out.append(q)
            elif inside(p):
                out.append(cut(p, q))
    return np.array(out)


def image_rect(camera: Camera) -> np.ndarray:
    w, h = camera.width, camera.height
    return np.array([[-0.5, -0.5], [w - 0.5, -0.5], [w - 0.5, h - 0.5], [-0.5, h - 0.5]])[::-1]


def ccw(poly: np.ndarray) -> np.ndarray:
    """The polygon ordered counter-clockwise in the (u, v) plane's own orientation."""
    x, y = poly[:, 0], poly[:, 1]
    signed = 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))
    return poly if signed > 0 else poly[::-1]


# -- projections of the model -------------------------------------------------
def vehicle_hull_px(camera: Camera, v) -> np.ndarray | None:
    """Projected hull of a vehicle's 16 model vertices, None if any is behind the camera."""
    uv, z = camera.project(vertices_world(v.shape, v.pose), distort=False)
    if np.any(z <= 0.1):
        return None
    return ccw(convex_hull(uv))


def fraction_in_image(camera: Camera, hull: np.ndarray | None) -> float:
    if hull is None:
        return 0.0
    return polygon_area(clip_convex(hull, ccw(image_rect(camera)))) / max(polygon_area(hull), 1e-9)


def coverage(camera: Camera, hull: np.ndarray | None, cover: np.ndarray | None) -> float:
    """Fraction of ``hull``'s area inside ``cover`` (both projected, convex)."""
    if hull is None or cover is None:
        return 0.0
    return polygon_area(clip_convex(hull, cover)) / max(polygon_area(hull), 1e-9)


def box_hull_px(camera: Camera, corners: np.ndarray) -> np.ndarray | None:
    uv, z = camera.project(corners, distort=False)
    if np.any(z <= 0.1):
        return None
    return ccw(convex_hull(uv))


def ray_hits_box_before(camera: Camera, points: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """For (N, 3) world points: does the segment camera → point pass through the
    box (an oriented box given by its 8 corners, as from occluder_boxes_world)?

    Slab test in the box frame: the box is c + Σ e_i α_i with |α_i| ≤ ½.
    """
    c = corners.mean(axis=0)
    # edges of the box: corner 0 to its neighbours along the box's x, y (in plane) and z
    ex = corners[2] - corners[0]
    ey = corners[1] - corners[0]
    ez = corners[4] - corners[0]
    E = np.stack([ex, ey, ez])  # rows: edge vectors
    C = camera.center_world
    d = points - C
    # coordinates along each edge, normalised: α = (p − c) · e / ‖e‖², box is |α| ≤ ½
    n2 = (E * E).sum(axis=1)
    o = (C - c) @ E.T / n2
    dd = d @ E.T / n2
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (-0.5 - o) / dd
        t2 = (0.5 - o) / dd
    tmin = np.where(dd == 0, np.where(np.abs(o) <= 0.5, -np.inf, np.inf), np.minimum(t1, t2)).max(axis=1)
    tmax = np.where(dd == 0, np.where(np.abs(o) <= 0.5, np.inf, -np.inf), np.maximum(t1, t2)).min(axis=1)
    # the segment is t ∈ [0, 1); a hit strictly before the point
    return (tmax >= tmin) & (tmax > 0) & (tmin < 1.0 - 1e-6)


def totally_hidden_by(camera: Camera, v, boxes: list[np.ndarray]) -> bool:
    """Every model vertex of ``v`` hidden behind one of the boxes (rays blocked)."""
    pts = vertices_world(v.shape, v.pose)
    hit = np.zeros(len(pts), bool)
    for b in boxes:
        hit |= ray_hits_box_before(camera, pts, b)
    return bool(hit.all())


def plate_long_edge_px(camera: Camera, v) -> float:
    """Longest projected top edge of the front and rear plates facing the camera (pixels), 0 if none."""
    best = 0.0
    C = camera.center_world
    for key, quad in plate_corners_world(v.shape, v.pose).items():
        # facing the camera: the plate's outward normal (±x of the vehicle) points toward C
        sgn = 1.0 if key == "front" else -1.0
        normal = sgn * np.array([math.cos(v.pose.yaw), math.sin(v.pose.yaw), 0.0])
        if np.dot(C - quad.mean(axis=0), normal) <= 0:
            continue
        uv, z = camera.project(quad, distort=False)
        if np.any(z <= 0.1):
            continue
        inside = np.all((uv[:, 0] >= 0) & (uv[:, 0] < camera.width) & (uv[:, 1] >= 0) & (uv[:, 1] < camera.height))
        if inside:
            best = max(best, float(np.linalg.norm(uv[1] - uv[0])), float(np.linalg.norm(uv[2] - uv[3])))
    return best


# -- the world simulation -------------------------------------------------------
@lru_cache(maxsize=None)
def scenario(name: str):
    return load_scenario(SCENARIOS / f"{name}.yaml")


def test_world_state_matches_the_motion():
    sc = scenario("demo")
    states = list(simulate(sc))
    assert len(states) == sc.n_frames
    assert [s.frame for s in states] == list(range(sc.n_frames))
    ws = states[45]
    assert isinstance(ws, WorldState) and ws.time_s == pytest.approx(45 / sc.fps)
    assert [v.id for v in ws.vehicles] == sorted(v.id for v in ws.vehicles)
    # vehicle 1 drives west in lane 0 from x = 55 at 12 m/s: x = 55 − 12 t, y = +1.75, yaw = π
    v1 = next(v for v in ws.vehicles if v.id == 1)
    assert v1.pose.x == pytest.approx(55.0 - 12.0 * 1.5) and v1.pose.y == pytest.approx(1.75)
    assert abs(abs(v1.pose.yaw) - math.pi) < 1e-9 and v1.speed_mps == pytest.approx(12.0)
    assert world_at(sc, 45) == ws
    assert v1.plate_text == "DM-1234" and v1.plate_style == "eu"


def test_vehicles_enter_at_start_and_leave_at_the_end():
    sc = scenario("demo")
    ids = [[v.id for v in world_at(sc, k).vehicles] for k in range(sc.n_frames)]
    assert 3 not in ids[29] and 3 in ids[30]  # start_s = 1.0 s
    doc = dict(sc.resolved)
    doc["duration_s"] = 12.0
    long = scenario_from_dict(doc)
    # vehicle 1: 95 m at 12 m/s, gone after 7.92 s
    assert 1 in [v.id for v in world_at(long, 237).vehicles]
    assert 1 not in [v.id for v in world_at(long, 238).vehicles]


def test_world_at_rejects_bad_frames():
    with pytest.raises(ValueError, match="frame"):
        world_at(scenario("demo"), -1)


def _oriented_overlap(a, b) -> bool:
    """Separating-axis test of two vehicles' ground footprints (length × width boxes)."""
    def corners(v):
        c, s = math.cos(v.pose.yaw), math.sin(v.pose.yaw)
        hl, hw = v.shape.length / 2, v.shape.width / 2
        return np.array([[v.pose.x + c * dx - s * dy, v.pose.y + s * dx + c * dy]
                         for dx, dy in ((hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw))])
    A, B = corners(a), corners(b)
    for P in (A, B):
        for i in range(2):
            axis = P[i + 1] - P[i]
            n = np.array([-axis[1], axis[0]])
            pa, pb = A @ n, B @ n
            if pa.max() < pb.min() or pb.max() < pa.min():
                return False
    return True


@pytest.mark.parametrize("name", ["demo", "partial_occlusion", "total_occlusion", "sign_occlusion", "turning",
                                  "passing", "highway_multi", "dense_50", "plates_10", "aerial_multi",
                                  "aerial_turning", "aerial_passing", "aerial_sign"])
def test_no_two_vehicles_collide(name):
    sc = scenario(name)
    world = World(sc)
    for k in range(0, sc.n_frames, 3):
        vs = world.at(k).vehicles
        xy = np.array([[v.pose.x, v.pose.y] for v in vs]).reshape(-1, 2)
        r = np.array([math.hypot(v.shape.length, v.shape.width) / 2 for v in vs])
        # bounding circles first: ‖c_i − c_j‖ < r_i + r_j
        d = np.linalg.norm(xy[:, None] - xy[None], axis=-1)
        close = np.argwhere(np.triu(d < r[:, None] + r[None], 1))
        for i, j in close:
            assert not _oriented_overlap(vs[i], vs[j]), f"{name} frame {k}: vehicles {vs[i].id} and {vs[j].id}"


# -- the canonical scenarios' geometry ---------------------------------------------------
def _frames(name):
    sc = scenario(name)
    world = World(sc)
    return sc, [world.at(k) for k in range(sc.n_frames)]


def _occluder_coverage(sc, v, occ_index):
    cam = sc.camera
    boxes = occluder_boxes_world(sc.occluders[occ_index])
    hull = vehicle_hull_px(cam, v)
    return max(coverage(cam, hull, box_hull_px(cam, b)) for b in boxes), totally_hidden_by(cam, v, boxes)


def _series(name, vid, occ_index):
    sc, frames = _frames(name)
    out = []
    for ws in frames:
        v = next((v for v in ws.vehicles if v.id == vid), None)
        if v is None:
            out.append((None, 0.0, False))
            continue
        cov, total = _occluder_coverage(sc, v, occ_index)
        out.append((fraction_in_image(sc.camera, vehicle_hull_px(sc.camera, v)), cov, total))
    return out


def test_demo_van_goes_behind_the_tree_and_a_plate_is_visible():
    sc, frames = _frames("demo")
    s = _series("demo", 2, 0)
    assert max(c for _, c, _ in s) > 0.5  # the van passes behind the tree
    assert any(f == 1.0 and c == 0.0 for f, c, _ in s)  # and is in clear view before
    plates = [plate_long_edge_px(sc.camera, v) for ws in frames for v in ws.vehicles]
    assert max(plates) >= 18.0


def test_partial_occlusion_is_partial():
    sc, frames = _frames("partial_occlusion")
    cam = sc.camera
    cover = []
    for ws in frames:
        v = {u.id: u for u in ws.vehicles}
        if 1 in v and 2 in v:
            # the van (near lane) in front of the sedan (far lane)
            cover.append(coverage(cam, vehicle_hull_px(cam, v[2]), vehicle_hull_px(cam, v[1])))
            assert fraction_in_image(cam, vehicle_hull_px(cam, v[2])) == pytest.approx(1.0)
    assert 0.3 < max(cover) < 0.9
    assert cover[0] == 0.0 and cover[-1] == 0.0  # clear before and after


@pytest.mark.parametrize("name, vid, occ, total", [
    ("total_occlusion", 1, 0, True),  # the hatchback behind the parked truck
    ("sign_occlusion", 1, 0, True),  # the sedan wholly behind the sign
    ("aerial_sign", 1, 0, True),  # the sedan wholly under the overpass
])
def test_vehicle_disappears_behind_the_occluder_and_reappears(name, vid, occ, total):
    s = _series(name, vid, occ)
    hidden = [k for k, (_, c, t) in enumerate(s) if (t if total else c >= 0.95)]
    assert len(hidden) >= 10, "hidden for a third of a second at least"
    first, last = hidden[0], hidden[-1]
    visible = [k for k, (f, c, _) in enumerate(s) if f is not None and f > 0.9 and c < 0.3]
    assert any(k < first for k in visible) and any(k > last for k in visible)
    if total:
        # the whole projected hull inside the occluder's projected footprint too
        assert all(s[k][1] > 0.999 for k in hidden)


def test_sign_occlusion_plate_readable_after_reappearing():
    sc, frames = _frames("sign_occlusion")
    s = _series("sign_occlusion", 1, 0)
    last_hidden = max(k for k, (_, c, _) in enumerate(s) if c >= 0.95)
    after = [plate_long_edge_px(sc.camera, v) for ws in frames[last_hidden:] for v in ws.vehicles if v.id == 1]
    assert max(after) >= 30.0


def test_turning_vehicle_turns_right_in_view():
    sc, frames = _frames("turning")
    track = [(ws.frame, v) for ws in frames for v in ws.vehicles if v.id == 1]
    yaws = np.unwrap([v.pose.yaw for _, v in track])
    # from north (π/2) to east (0): a right turn of −π/2
    assert yaws[0] == pytest.approx(math.pi / 2, abs=1e-6)
    # the spline meets the arc with at most ~1° of overshoot
    assert yaws.min() == pytest.approx(0.0, abs=0.015) and yaws[-1] == pytest.approx(0.0, abs=1e-6)
    turning = [v for (_, v), y in zip(track, yaws) if 0.05 < y < math.pi / 2 - 0.05]
    assert turning and all(fraction_in_image(sc.camera, vehicle_hull_px(sc.camera, v)) == pytest.approx(1.0)
                           for v in turning)
    # it stops at the stop line first
    assert any(v.speed_mps == 0.0 for _, v in track)


def test_passing_vehicles_cross_in_view():
    sc, frames = _frames("passing")
    dx = []
    for ws in frames:
        v = {u.id: u for u in ws.vehicles}
        if 1 in v and 2 in v:
            dx.append(v[2].pose.x - v[1].pose.x)
            if abs(dx[-1]) < 5.0:
                for u in v.values():
                    assert fraction_in_image(sc.camera, vehicle_hull_px(sc.camera, u)) == pytest.approx(1.0)
    assert dx[0] > 0 and dx[-1] < 0  # they pass each other


def _in_view(cam, v) -> bool:
    hull = vehicle_hull_px(cam, v)
    return hull is not None and fraction_in_image(cam, hull) >= 0.5 and np.ptp(hull[:, 1]) >= 8.0


def test_highway_has_a_dozen_in_view_entering_and_leaving():
    sc, frames = _frames("highway_multi")
    counts = [sum(_in_view(sc.camera, v) for v in ws.vehicles) for ws in frames]
    assert max(counts) >= 12
    assert sum(c >= 12 for c in counts) >= 30  # for a second at least
    present = [{v.id for v in ws.vehicles} for ws in frames]
    entered = present[-1] - present[0]
    left = present[0] - present[-1]
    assert len(entered) >= 5 and len(left) >= 1


def test_dense_50_shows_all_fifty():
    sc, frames = _frames("dense_50")
    assert len(sc.vehicles) == 50
    seen = {v.id for ws in frames for v in ws.vehicles if _in_view(sc.camera, v)}
    assert len(seen) == 50


def test_plates_10_every_plate_reaches_90_px_unhidden():
    sc, frames = _frames("plates_10")
    cam = sc.camera
    assert len({v.plate_text for v in sc.vehicles}) == 10
    best = {}
    for ws in frames:
        for v in ws.vehicles:
            px = plate_long_edge_px(cam, v)
            if px < 90.0:
                continue
            # the plate not behind another vehicle (its body box)
            quad = plate_corners_world(v.shape, v.pose)["front"]
            others = [_box_corners_of(u) for u in ws.vehicles if u.id != v.id]
            if not any(ray_hits_box_before(cam, quad, b).any() for b in others):
                best[v.id] = max(best.get(v.id, 0.0), px)
    assert sorted(best) == sorted(v.id for v in sc.vehicles), best


def test_plates_10_every_vehicle_is_whole_and_unhidden_for_45_frames():
    """Table I in tracker mode needs a track on every vehicle: kcmk3d births from blobs clear
    of the border.  Each vehicle, the van included, is whole (all 16 model vertices ≥ 3 px
    inside the image) and no nearer vehicle's hull covers 5 % of its own in ≥ 45 frames
    (measured with these hulls: 52 for the van, 97–135 for the others; the render's ground truth:
    55 and 107–133 frames whole, clear of the border and 'normal')."""
    sc, frames = _frames("plates_10")
    cam = sc.camera
    clear = dict.fromkeys((v.id for v in sc.vehicles), 0)
    for ws in frames:
        hulls = {v.id: vehicle_hull_px(cam, v) for v in ws.vehicles}
        dist = {v.id: math.hypot(v.pose.x - cam.center_world[0], v.pose.y - cam.center_world[1]) for v in ws.vehicles}
        for v in ws.vehicles:
            uv, z = cam.project(vertices_world(v.shape, v.pose), distort=False)
            whole = bool(np.all(z > 0.1) and np.all((uv >= 3) & (uv <= [cam.width - 4, cam.height - 4])))
            cover = max((coverage(cam, hulls[v.id], hulls[u]) for u in hulls if dist[u] < dist[v.id]), default=0.0)
            clear[v.id] += whole and cover < 0.05
    assert min(clear.values()) >= 45, clear


def _box_corners_of(v) -> np.ndarray:
    from synth.world import _box_corners
    return _box_corners(v.pose.x, v.pose.y, v.pose.yaw, v.shape.length, v.shape.width, v.shape.clearance,
                        v.shape.clearance + v.shape.roof_height)


def test_occluder_boxes_follow_kind_and_yaw():
    from synth.scenario import Occluder
    sign = occluder_boxes_world(Occluder("sign", 1.0, 2.0, 90.0, width_m=1.2, depth_m=0.1, height_m=2.8,
                                         panel_height_m=0.9))
    panel = sign[0]
    # yaw 90°: the panel's width runs along y
    assert np.ptp(panel[:, 1]) == pytest.approx(1.2) and np.ptp(panel[:, 0]) == pytest.approx(0.1)
    assert panel[:, 2].min() == pytest.approx(1.9) and panel[:, 2].max() == pytest.approx(2.8)
    b = occluder_boxes_world(Occluder("building", 0.0, 0.0, 0.0, width_m=12.0, depth_m=8.0, height_m=8.0))[0]
    assert np.ptp(b, axis=0) == pytest.approx([12.0, 8.0, 8.0])


def test_ray_box_helper_on_a_known_case():
    # a camera at the origin looking along +x; a unit box at x = 5 hides a point at x = 10 behind it
    cam = Camera.look_at([0.0, 0.0, 0.5], [10.0, 0.0, 0.5], 64, 48, hfov_deg=60.0)
    from synth.world import _box_corners
    box = _box_corners(5.0, 0.0, 0.0, 1.0, 1.0, 0.0, 1.0)
    pts = np.array([[10.0, 0.0, 0.5], [3.0, 0.0, 0.5], [10.0, 3.0, 0.5]])
    assert ray_hits_box_before(cam, pts, box).tolist() == [True, False, False]


# -- the aerial scenarios (a near-top-down, possibly moving camera: each frame's own) -------------
AERIAL = ("aerial_multi", "aerial_turning", "aerial_passing", "aerial_sign")


def _aerial_in_view(cam, v) -> bool:
    """At least half the projected hull in the image and 8 px long (a car is ~ 20 × 8 px here)."""
    hull = vehicle_hull_px(cam, v)
    return hull is not None and fraction_in_image(cam, hull) >= 0.5 and np.ptp(hull, axis=0).max() >= 8.0


@pytest.mark.parametrize("name", AERIAL)
def test_aerial_cameras_look_nearly_straight_down_from_50_to_150_m(name):
    sc = scenario(name)
    R, t = sc.camera_poses()
    C = -np.einsum("fji,fj->fi", R, t)  # C = −Rᵀ t
    assert np.all((C[:, 2] >= 50.0) & (C[:, 2] <= 150.0))
    # the optical axis (R's third row) within 25° of the nadir (0, 0, −1)
    assert np.all(-R[:, 2, 2] > math.cos(math.radians(25.0)))
    assert (sc.width, sc.height) == (320, 240)
    assert sc.camera_moves == (name != "aerial_sign")


def test_aerial_multi_has_a_dozen_in_view_and_dark_slow_ones_start_halfway():
    sc, frames = _frames("aerial_multi")
    counts = [sum(_aerial_in_view(sc.camera_at(ws.frame), v) for v in ws.vehicles) for ws in frames]
    assert min(counts) >= 12, counts
    present = [{v.id for v in ws.vehicles} for ws in frames]
    assert len(present[-1] - present[0]) >= 5 and len(present[0] - present[-1]) >= 3  # entering and leaving
    half = sc.n_frames // 2
    for vid in (1, 2, 3):
        spec = next(s for s in sc.vehicles if s.id == vid)
        assert sum(spec.color_rgb) < 0.4  # dark
        speeds = [next(v.speed_mps for v in ws.vehicles if v.id == vid) for ws in frames]
        assert all(s == 0.0 for s in speeds[:half]) and speeds[-1] > 0.5 and max(speeds) <= 4.0
        assert all(_aerial_in_view(sc.camera_at(ws.frame), next(v for v in ws.vehicles if v.id == vid))
                   for ws in frames)


def test_aerial_turning_vehicle_turns_right_in_view_of_the_moving_camera():
    sc, frames = _frames("aerial_turning")
    track = [(ws.frame, v) for ws in frames for v in ws.vehicles if v.id == 1]
    yaws = np.unwrap([v.pose.yaw for _, v in track])
    assert yaws[0] == pytest.approx(math.pi / 2, abs=1e-6) and yaws.min() == pytest.approx(0.0, abs=0.015)
    assert any(v.speed_mps == 0.0 for _, v in track)  # the stop at the stop line
    turning = [(k, v) for (k, v), y in zip(track, yaws) if 0.05 < y < math.pi / 2 - 0.05]
    assert turning and all(fraction_in_image(sc.camera_at(k), vehicle_hull_px(sc.camera_at(k), v))
                           == pytest.approx(1.0) for k, v in turning)


def test_aerial_passing_cars_pass_in_view_of_the_passing_camera():
    sc, frames = _frames("aerial_passing")
    for a, b in ((1, 2), (3, 4)):
        dx = []
        for ws in frames:
            v = {u.id: u for u in ws.vehicles}
            if a in v and b in v:
                dx.append(v[b].pose.x - v[a].pose.x)
                if abs(dx[-1]) < 5.0:
                    cam = sc.camera_at(ws.frame)
                    assert all(fraction_in_image(cam, vehicle_hull_px(cam, v[i])) == pytest.approx(1.0) for i in (a, b))
        assert dx[0] > 0 and dx[-1] < 0
    # the camera flies east along the road at 5 m/s, 90 m up
    R, t = sc.camera_poses()
    C = -np.einsum("fji,fj->fi", R, t)
    assert (C[-1, 0] - C[0, 0]) / ((sc.n_frames - 1) / sc.fps) == pytest.approx(5.0, abs=0.2)
