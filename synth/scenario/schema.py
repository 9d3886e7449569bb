"""The scenario schema: a YAML document (plain data) validated and resolved into
a :class:`~synth.scenario.model.Scenario` (docs/scenarios.md).

Every check raises ``ScenarioError(source, field_path, expected, found)``; the
limits are :data:`~synth.scenario.reader.SCHEMA_LIMITS`.  Vehicles are read by
:mod:`synth.scenario.vehicles`.
"""
from __future__ import annotations

import re
from typing import Any

import numpy as np

from ..camera import Camera, CameraError, intrinsics_from_fov
from ..camera_path import CameraJitter, CameraKeyframe, CameraPath, CameraPathError
from ..vehicle import preset
from .errors import MISSING, Verbatim, describe_found, short_repr
from .model import (OCCLUDER_COLORS, OCCLUDER_KINDS, OCCLUDER_SIZE_DEFAULTS, ROAD_KINDS, CameraSpec, Lighting,
                    Occluder, Road, Scenario)
from .reader import SCHEMA_LIMITS, FieldReader, join_path
from .vehicles import read_vehicles

__all__ = ["scenario_from_dict", "read_road", "read_camera", "read_camera_motion", "read_lighting", "read_occluder",
           "MAX_SEED", "MAX_CAMERA_KEYFRAMES"]

# Matched whole (re.fullmatch: a trailing newline is not allowed, as ``$`` would).
_NAME_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")
_TOP_REQUIRED = ("name", "duration_s", "camera", "vehicles")
_TOP_OPTIONAL = ("description", "seed", "fps", "resolution", "road", "lighting", "occluders")
MAX_SEED = 2 ** 63 - 1
#: Keyframes a camera path may have.
MAX_CAMERA_KEYFRAMES = 1000


def scenario_from_dict(data: Any, source: str = "<memory>", seed: int | None = None) -> Scenario:
    """Validate and resolve a scenario given as plain data (what the YAML holds).

    Parameters
    ----------
    data : the document (a mapping); see docs/scenarios.md
    source : named in every error message (the file's path)
    seed : overrides the document's ``seed``

    Returns
    -------
    The resolved :class:`Scenario`; its ``as_dict()`` (``resolved``) is plain
    data with every default and random choice written out, which loads back to
    an equal Scenario.

    Raises
    ------
    ScenarioError : naming ``source``, the field path, what was expected and found
    """
    r = FieldReader(source)
    if data is None:
        r.fail("", "a mapping of scenario fields (name, duration_s, camera, vehicles, ...)",
               Verbatim("an empty document"))
    top = r.mapping(data, "", _TOP_REQUIRED, _TOP_OPTIONAL)
    name = r.string(top["name"], "name", _NAME_RE, "a name of 1–64 letters, digits, '_', '-', '.' (starting "
                    "with a letter or digit)")
    description = r.string(top.get("description", ""), "description",
                           max_chars=SCHEMA_LIMITS.max_description_chars)
    if seed is not None:  # the caller's override (synth render --seed) is checked like the file's key
        seed = r.integer(int(seed) if isinstance(seed, np.integer) else seed, "--seed", lo=0, hi=MAX_SEED)
    else:
        seed = r.integer(top.get("seed", 0), "seed", lo=0, hi=MAX_SEED)
    fps, duration_s = _read_timing(r, top)
    width, height = _read_resolution(r, top)
    road = read_road(r, top.get("road", {}), "road")
    camera_spec = read_camera(r, top["camera"], "camera", width, height)
    if isinstance(top["camera"], dict) and "motion" in top["camera"]:
        times_s = np.arange(int(round(duration_s * fps))) / fps
        camera_spec = read_camera_motion(r, top["camera"]["motion"], "camera.motion", camera_spec, seed, times_s)
    lighting = read_lighting(r, top.get("lighting", {}), "lighting")
    occ_in = r.items(top.get("occluders", []), "occluders", "a list of occluders", SCHEMA_LIMITS.max_occluders)
    occluders = tuple(read_occluder(r, o, join_path("occluders", i)) for i, o in enumerate(occ_in))
    veh_in = r.items(top["vehicles"], "vehicles", "a list of vehicles", SCHEMA_LIMITS.max_vehicles)
    vehicles = tuple(read_vehicles(r, veh_in, seed, road))
    return Scenario(name=name, seed=seed, fps=fps, duration_s=duration_s, width=width, height=height,
                    camera_spec=camera_spec, road=road, lighting=lighting, occluders=occluders, vehicles=vehicles,
                    description=description, source=source)


def _read_timing(r: FieldReader, top: dict) -> tuple[float, float]:
    fps = r.number(top.get("fps", 30), "fps", lo=0.0, hi=240.0, lo_open=True)
    duration_s = r.number(top["duration_s"], "duration_s", lo=0.0, hi=3600.0, lo_open=True)
    if round(duration_s * fps) < 1:
        r.fail("duration_s", f"at least one frame (≥ {1 / fps:g} s at {fps:g} fps)", duration_s)
    return fps, duration_s


def _read_resolution(r: FieldReader, top: dict) -> tuple[int, int]:
    res = top.get("resolution", [640, 480])
    if not isinstance(res, list) or len(res) != 2:
        r.fail("resolution", "[width, height] in pixels", describe_found(res))
    width = r.integer(res[0], "resolution[0]", lo=16, hi=8192)
    height = r.integer(res[1], "resolution[1]", lo=16, hi=8192)
    for i, v in enumerate((width, height)):
        if v % 2:  # H.264 in yuv420p halves the chroma
            r.fail(f"resolution[{i}]", "an even number of pixels (H.264 video)", v)
    return width, height


def read_road(r: FieldReader, data: Any, path: str) -> Road:
    m = r.mapping(data, path, (), ("kind", "lanes_per_direction", "lane_width_m", "length_m", "shoulder_m"))
    d = Road()
    road = Road(
        kind=r.choice(m.get("kind", d.kind), join_path(path, "kind"), ROAD_KINDS),
        lanes_per_direction=r.integer(m.get("lanes_per_direction", d.lanes_per_direction),
                                      join_path(path, "lanes_per_direction"), lo=1, hi=6),
        lane_width_m=r.number(m.get("lane_width_m", d.lane_width_m), join_path(path, "lane_width_m"), lo=2.0, hi=6.0),
        length_m=r.number(m.get("length_m", d.length_m), join_path(path, "length_m"), lo=20.0, hi=5000.0),
        shoulder_m=r.number(m.get("shoulder_m", d.shoulder_m), join_path(path, "shoulder_m"), lo=0.0, hi=20.0),
    )
    if road.length_m / 2 < road.half_width_m + 10.0:
        r.fail(join_path(path, "length_m"),
               f"a road longer than its width plus 20 m (≥ {2 * road.half_width_m + 20:g})", road.length_m)
    return road


def read_camera(r: FieldReader, data: Any, path: str, width: int, height: int) -> CameraSpec:
    """Position, target, up, distortion and exactly one form of intrinsics; the
    camera must build, and a lens distortion must be one the renderer can invert."""
    intr = ("fx", "fy", "cx", "cy")
    m = r.mapping(data, path, ("position", "look_at"), ("hfov_deg", "K", *intr, "dist", "up", "motion"))
    position = r.vector(m["position"], join_path(path, "position"), 3)
    look_at = r.vector(m["look_at"], join_path(path, "look_at"), 3)
    up = r.vector(m.get("up", [0.0, 0.0, 1.0]), join_path(path, "up"), 3)
    dist = r.vector(m.get("dist", [0.0] * 5), join_path(path, "dist"), 5, bound=100.0)
    K = _read_intrinsics(r, m, path, width, height)
    view = np.subtract(look_at, position)
    if np.linalg.norm(view) < 1e-6:
        r.fail(join_path(path, "look_at"), "a point other than camera.position", look_at)
    if np.linalg.norm(up) < 1e-9:
        r.fail(join_path(path, "up"), "a non-zero direction", up)
    if np.linalg.norm(np.cross(view / np.linalg.norm(view), np.divide(up, np.linalg.norm(up)))) < 1e-6:
        r.fail(join_path(path, "look_at"), f"a viewing direction not parallel to camera.up = {up} (a camera looking "
               "straight down or up needs another 'up', e.g. up: [0, 1, 0])", look_at)
    spec = CameraSpec(position=tuple(position), look_at=tuple(look_at), up=tuple(up),
                      K=tuple(tuple(float(v) for v in row) for row in K), dist=tuple(dist))
    try:
        camera = spec.build(width, height)
    except CameraError as exc:
        text = str(exc)
        sub = "K" if "'K'" in text else ("dist" if "'dist'" in text else "")
        r.fail(join_path(path, sub) if sub else path, f"a valid camera ({text})", Verbatim("the values above"))
    if camera.has_distortion:
        _check_distortion(r, camera, join_path(path, "dist"), dist)
    return spec


def read_camera_motion(r: FieldReader, data: Any, path: str, spec: CameraSpec, seed: int,
                       times_s: np.ndarray) -> CameraSpec:
    """``camera.motion``: ``keyframes`` or ``pass``, and/or ``jitter`` (docs/scenarios.md).
    The pose must be defined at every frame (``times_s``).  A motion that moves
    nothing (no keyframes, a pass at 0 m/s, no jitter) leaves the camera static."""
    m = r.mapping(data, path, (), ("keyframes", "pass", "jitter"))
    if "keyframes" in m and "pass" in m:
        r.fail(path, "one of keyframes or pass, not both", Verbatim("both"))
    keys, speed, heading, jitter = [], None, 0.0, None
    if "keyframes" in m:
        kp = join_path(path, "keyframes")
        items = r.items(m["keyframes"], kp, "a list of keyframes {time_s, position, look_at}", MAX_CAMERA_KEYFRAMES, 1)
        last = 0.0
        for i, k in enumerate(items):
            ki = join_path(kp, i)
            km = r.mapping(k, ki, ("time_s", "position", "look_at"))
            t = r.number(km["time_s"], join_path(ki, "time_s"), lo=last, hi=3600.0, lo_open=True)
            keys.append(CameraKeyframe(t, r.vector(km["position"], join_path(ki, "position"), 3),
                                       r.vector(km["look_at"], join_path(ki, "look_at"), 3)))
            last = t
    if "pass" in m:
        pp = join_path(path, "pass")
        pm = r.mapping(m["pass"], pp, ("speed_mps",), ("heading_deg",))
        speed = r.number(pm["speed_mps"], join_path(pp, "speed_mps"), lo=0.0, hi=300.0)
        heading = r.number(pm.get("heading_deg", 0.0), join_path(pp, "heading_deg"), lo=-360.0, hi=360.0)
    if "jitter" in m:
        jp = join_path(path, "jitter")
        jm = r.mapping(m["jitter"], jp, (), ("position_m", "rotation_deg", "frequency_hz", "seed"))
        jitter = CameraJitter(
            position_m=r.number(jm.get("position_m", 0.0), join_path(jp, "position_m"), lo=0.0, hi=10.0),
            rotation_deg=r.number(jm.get("rotation_deg", 0.0), join_path(jp, "rotation_deg"), lo=0.0, hi=10.0),
            frequency_hz=r.number(jm.get("frequency_hz", 0.5), join_path(jp, "frequency_hz"), lo=0.0, hi=10.0,
                                  lo_open=True),
            seed=r.integer(jm.get("seed", seed), join_path(jp, "seed"), lo=0, hi=MAX_SEED))
    try:
        motion = CameraPath(spec.position, spec.look_at, spec.up, tuple(keys), speed, heading, jitter)
        if not motion.moves:
            return spec
        motion.poses_at(times_s)  # defined at every frame
    except CameraPathError as exc:
        r.fail(path, "a camera path whose view is defined at every frame", Verbatim(str(exc)))
    return CameraSpec(spec.position, spec.look_at, spec.up, spec.K, spec.dist, motion)


def _read_intrinsics(r: FieldReader, m: dict, path: str, width: int, height: int) -> np.ndarray:
    """K (3×3) from exactly one of ``hfov_deg``, ``K`` or ``fx, fy, cx, cy``."""
    intr = ("fx", "fy", "cx", "cy")
    given = [k for k in intr if k in m]
    forms = ("hfov_deg" in m) + ("K" in m) + bool(given)
    if forms != 1:
        present = [k for k in ("hfov_deg", "K", *intr) if k in m]
        r.fail(path, "exactly one of hfov_deg, K, or all of fx, fy, cx, cy",
               Verbatim(f"keys {present}" if present else "none of them"))
    if "hfov_deg" in m:
        hfov = r.number(m["hfov_deg"], join_path(path, "hfov_deg"), lo=0.0, hi=180.0, lo_open=True, hi_open=True)
        return intrinsics_from_fov(width, height, hfov)
    if "K" in m:
        rows = m["K"]
        if not isinstance(rows, list) or len(rows) != 3:
            r.fail(join_path(path, "K"), "a 3×3 matrix [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]", describe_found(rows))
        return np.array([r.vector(row, join_path(join_path(path, "K"), i), 3, bound=1e6) for i, row in enumerate(rows)])
    missing = [k for k in intr if k not in m]
    if missing:
        r.fail(join_path(path, missing[0]), "all four of fx, fy, cx, cy", MISSING)
    fx, fy = (r.number(m[k], join_path(path, k), lo=0.0, hi=1e6, lo_open=True) for k in ("fx", "fy"))
    cx, cy = (r.number(m[k], join_path(path, k), lo=-1e6, hi=1e6) for k in ("cx", "cy"))
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])


def _check_distortion(r: FieldReader, camera: Camera, path: str, dist: list[float]) -> None:
    """The renderer draws a pinhole image on a canvas enlarged by the margin the
    distortion needs (synth.lens) and resamples it: the distortion must be
    invertible over the image and the margin at most ``max_distortion_margin``
    image sizes.  Checked on the image's border and a 65 × 65 grid inside (the
    whole image is checked again when rendering)."""
    W, H = camera.width, camera.height
    u = np.linspace(0.0, W - 1.0, min(W, 257))
    v = np.linspace(0.0, H - 1.0, min(H, 257))
    border = np.concatenate([np.stack([u, np.zeros_like(u)], -1), np.stack([u, np.full_like(u, H - 1.0)], -1),
                             np.stack([np.zeros_like(v), v], -1), np.stack([np.full_like(v, W - 1.0), v], -1)])
    gu, gv = np.meshgrid(np.linspace(0.0, W - 1.0, 65), np.linspace(0.0, H - 1.0, 65))
    uv = np.concatenate([border, np.stack([gu.ravel(), gv.ravel()], -1)])
    with np.errstate(all="ignore"):
        xy = camera.undistort_pixels(uv)
        K = camera.K
        # pinhole pixels the output pixels look at: u_r = fx x + s y + cx, v_r = fy y + cy
        ur = K[0, 0] * xy[:, 0] + K[0, 1] * xy[:, 1] + K[0, 2]
        vr = K[1, 1] * xy[:, 1] + K[1, 2]
        # and back: distort(undistort(uv)) must give uv again
        back = camera.distort_normalized(xy)
        ub = K[0, 0] * back[:, 0] + K[0, 1] * back[:, 1] + K[0, 2]
        vb = K[1, 1] * back[:, 1] + K[1, 2]
    expected = (f"a lens distortion the renderer can invert over the image, with a render margin of at most "
                f"{SCHEMA_LIMITS.max_distortion_margin:g}× the image size")
    if not (np.all(np.isfinite(ur)) and np.all(np.isfinite(vr))
            and np.all(np.abs(ub - uv[:, 0]) < 0.01) and np.all(np.abs(vb - uv[:, 1]) < 0.01)):
        r.fail(path, expected, Verbatim(f"{short_repr(dist)}: not invertible at some pixels"))
    mx = max(0.0, -float(ur.min()), float(ur.max()) - (W - 1))
    my = max(0.0, -float(vr.min()), float(vr.max()) - (H - 1))
    lim = SCHEMA_LIMITS.max_distortion_margin
    if mx > lim * W - 2 or my > lim * H - 2:
        r.fail(path, expected, Verbatim(f"{short_repr(dist)}: it needs a margin of {mx:.0f}×{my:.0f} px around "
                                        f"{W}×{H}"))


def read_lighting(r: FieldReader, data: Any, path: str) -> Lighting:
    m = r.mapping(data, path, (), ("sun_direction", "sun_intensity", "ambient", "sky_color"))
    d = Lighting()
    sun = np.array(r.vector(m.get("sun_direction", list(d.sun_direction)), join_path(path, "sun_direction"), 3))
    norm = float(np.linalg.norm(sun))
    if norm < 1e-9:
        r.fail(join_path(path, "sun_direction"), "a non-zero direction", sun.tolist())
    if abs(norm - 1.0) > 1e-9:
        # d̂ = d / ‖d‖ (kept as given when already unit, so a resolved file reloads bit-identical)
        sun = sun / norm
    if sun[2] >= -1e-6:
        r.fail(join_path(path, "sun_direction"), "a direction pointing down (z < 0): the way the sunlight travels",
               m.get("sun_direction", list(d.sun_direction)))
    return Lighting(
        sun_direction=tuple(float(v) for v in sun),
        sun_intensity=r.number(m.get("sun_intensity", d.sun_intensity), join_path(path, "sun_intensity"), lo=0.0,
                               hi=1000.0),
        ambient=r.number(m.get("ambient", d.ambient), join_path(path, "ambient"), lo=0.0, hi=1.0),
        sky_color_rgb=tuple(r.rgb(m.get("sky_color", list(d.sky_color_rgb)), join_path(path, "sky_color"))))


def read_occluder(r: FieldReader, data: Any, path: str) -> Occluder:
    """An occluder of a known kind with only that kind's size keys."""
    if not isinstance(data, dict):
        r.fail(path, "a mapping with kind, position, ...", describe_found(data))
    if "kind" not in data:
        r.fail(join_path(path, "kind"), f"one of {', '.join(OCCLUDER_KINDS)} (this field is required)", MISSING)
    kind = r.choice(data["kind"], join_path(path, "kind"), OCCLUDER_KINDS)
    sizes = OCCLUDER_SIZE_DEFAULTS[kind]
    m = r.mapping(data, path, ("kind", "position"), ("yaw_deg", "color", *sizes))
    x, y = r.vector(m["position"], join_path(path, "position"), 2)
    yaw_deg = r.number(m.get("yaw_deg", 0.0), join_path(path, "yaw_deg"), lo=-360.0, hi=360.0)
    color = r.rgb(m.get("color", list(OCCLUDER_COLORS[kind])), join_path(path, "color"))
    size = {k: r.number(m.get(k, v), join_path(path, k), lo=0.0, hi=500.0, lo_open=True) for k, v in sizes.items()}
    if kind in ("sign", "overpass") and size["panel_height_m"] >= size["height_m"]:
        on = "the panel sits on the pole" if kind == "sign" else "the deck sits on its piers"
        r.fail(join_path(path, "panel_height_m"),
               f"less than height_m = {size['height_m']:g} ({on})", size["panel_height_m"])
    if kind == "parked_truck":
        t = preset("truck")
        dims = {"width_m": t.length, "depth_m": t.width, "height_m": t.clearance + t.roof_height, "panel_height_m": 0.0}
    else:
        dims = {"width_m": size["width_m"], "depth_m": size.get("depth_m", size["width_m"]),
                "height_m": size["height_m"], "panel_height_m": size.get("panel_height_m", 0.0)}
    return Occluder(kind=kind, x_m=x, y_m=y, yaw_deg=yaw_deg, color_rgb=color, **dims)
