"""Small rendered frames of the vehicle model for the fitting tests.

The model's faces are filled with OpenCV in painter's order (back faces culled,
flat-shaded by their normal) over a blurred-noise road, seen by a calibrated
camera like the ``passing`` scenario's — fast, no OpenGL, and the true shape and
pose are known exactly.
"""
from __future__ import annotations

import cv2
import numpy as np

from synth.camera import Camera
from synth.vehicle import KERNELS, Pose, VehicleShape, vertices_world


def camera(width: int = 640, height: int = 480) -> Camera:
    return Camera.look_at((-20.0, -9.0, 7.0), (30.0, 0.0, 0.0), width, height, hfov_deg=50.0)


def background(cam: Camera, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    noise = cv2.GaussianBlur(rng.normal(0, 1, (cam.height, cam.width)).astype(np.float32), (0, 0), 2.0)
    grey = np.clip(105 + 12 * noise / noise.std(), 0, 255).astype(np.uint8)
    return cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR)


def draw(img: np.ndarray, cam: Camera, shape: VehicleShape, pose: Pose, colour=(60, 60, 170)) -> np.ndarray:
    """Fill the vehicle's faces into ``img`` (in place, returned)."""
    V = vertices_world(shape, pose)
    C = cam.center_world
    faces = []
    for k, face in enumerate(KERNELS):
        P = V[list(face)]
        n = np.cross(P, np.roll(P, -1, axis=0)).sum(axis=0)
        n /= np.linalg.norm(n)
        if np.dot(n, C - P[0]) <= 0:
            continue
        uv, _ = cam.project(P)
        # Lambert under a sun from up, ahead and to the left: adjacent faces differ
        shade = 0.35 + 0.65 * max(0.0, float(np.dot(n, (0.45, 0.35, 0.82))))
        glass = k in (2, 4, 9, 10)
        col = tuple(int(min(255, c * shade * (0.5 if glass else 1.0) + (25 if glass else 0))) for c in colour)
        faces.append((float(np.linalg.norm(P.mean(axis=0) - C)), uv, col))
    for _, uv, col in sorted(faces, key=lambda f: -f[0]):
        cv2.fillPoly(img, [np.round(uv * 16).astype(np.int32)], col, cv2.LINE_AA, shift=4)
    return img


def frame(shape: VehicleShape, pose: Pose, cam: Camera | None = None, seed: int = 0) -> tuple[Camera, np.ndarray]:
    cam = cam or camera()
    return cam, draw(background(cam, seed), cam, shape, pose)


def sequence(shape: VehicleShape, n: int = 6, cam: Camera | None = None) -> tuple[Camera, list[np.ndarray], np.ndarray]:
    """``n`` frames of one vehicle driving past and turning (2.5 m and 0.12 rad a frame):
    the views differ, as along a track.  Returns the camera, the frames and the (n, 3)
    true poses."""
    cam = cam or camera()
    poses = np.array([[-6.0 + 2.5 * k, -1.8 + 0.3 * k, 0.05 + 0.12 * k] for k in range(n)])
    return cam, [frame(shape, Pose(*X), cam, seed=k)[1] for k, X in enumerate(poses)], poses
