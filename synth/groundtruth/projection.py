"""Projected scene objects and the image-space helpers of the ground truth:
boxes, crops, silhouette supersets, polygon areas.  Pure numpy (and cv2 fills)."""
from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Mapping, Sequence

import cv2
import numpy as np

from ..camera import Camera
from ..vehicle import KERNELS, N_KERNELS, VehicleShape, face_normals_vehicle, plate_corners_vehicle, vertices_vehicle

__all__ = ["SceneObject", "ProjectedObject", "project_object", "project_static", "polygons_area_px",
           "polygon_area_px", "ModelGeometry", "model_geometry", "KERNEL_INDEX", "KERNEL_CENTROID", "BOX_PAD_PX",
           "Crop", "boxes_overlap", "crop_of", "mask_box", "local_box_corners", "silhouette_superset",
           "disjoint_groups"]

#: Padding (px) of projected boxes when deciding what may overlap what.
BOX_PAD_PX = 2.0
#: An integer pixel window [x0, x1) × [y0, y1).
Crop = tuple[int, int, int, int]


@dataclass(frozen=True)
class SceneObject:
    """Everything that can hide something: its world triangles and an owner key
    (a vehicle id ≥ 1, or 0 for static occluders)."""

    owner_id: int
    triangles_world: np.ndarray  # (M, 3, 3) metres


class ProjectedObject:
    """One object's projection this frame, for culling and the ray tests.

    ``box_px`` = [u0, v0, u1, v1] of its image (infinite when it straddles the
    camera plane, empty when wholly behind); ``triangles_uv`` (M, 3, 2) when it is
    wholly in front; ``triangle_boxes_uv`` (M, 4), computed on first use: empty for
    triangles wholly behind the camera (they hide nothing), infinite for those
    that straddle it.
    """

    def __init__(self, owner_id: int, triangles_world: np.ndarray, uv: np.ndarray, z: np.ndarray):
        self.owner_id = owner_id
        self.triangles_world = triangles_world
        self._tri_uv = uv.reshape(-1, 3, 2)
        self._tri_z = z.reshape(-1, 3)
        self.z_min_m, self.z_max_m = float(z.min()), float(z.max())
        front = z > 1e-6
        self._all_front = bool(front.all())
        if self._all_front:
            self.box_px = np.concatenate([uv.min(axis=0), uv.max(axis=0)])
        elif not front.any():
            self.box_px = np.array([np.inf, np.inf, -np.inf, -np.inf])
        else:
            self.box_px = np.array([-np.inf, -np.inf, np.inf, np.inf])

    @functools.cached_property
    def triangle_z_min_m(self) -> np.ndarray:
        """(M,) nearest camera depth of each triangle (nothing farther can hide a point)."""
        return self._tri_z.min(axis=1)

    @property
    def triangles_uv(self) -> np.ndarray | None:
        return self._tri_uv if self._all_front else None

    @functools.cached_property
    def triangle_boxes_uv(self) -> np.ndarray:
        boxes = np.concatenate([self._tri_uv.min(axis=1), self._tri_uv.max(axis=1)], axis=1)
        if not self._all_front:
            behind = np.all(self._tri_z <= 1e-6, axis=1)
            straddles = np.any(self._tri_z <= 1e-6, axis=1) & ~behind
            boxes[behind] = [np.inf, np.inf, -np.inf, -np.inf]
            boxes[straddles] = [-np.inf, -np.inf, np.inf, np.inf]
        return boxes


def project_object(camera: Camera, owner_id: int, triangles_world: np.ndarray,
                   projection: tuple[np.ndarray, np.ndarray] | None = None) -> ProjectedObject:
    """Project ``triangles_world`` (M, 3, 3), or wrap a ``projection`` (uv, z) already made."""
    uv, z = projection if projection is not None else camera.project(triangles_world.reshape(-1, 3))
    return ProjectedObject(owner_id, triangles_world, uv, z)


def project_static(camera: Camera, objects: Sequence[SceneObject]) -> list[ProjectedObject]:
    """Project the static occluders once per run (once per frame for a moving camera), for
    :func:`frame_ground_truth`."""
    return [project_object(camera, o.owner_id, o.triangles_world) for o in objects]


@dataclass(frozen=True)
class ModelGeometry:
    """What the ground truth needs of one shape, in the vehicle frame (computed once per shape)."""

    vertices: np.ndarray  # (16, 3)
    normals: np.ndarray  # (11, 3) outward kernel normals
    plates: np.ndarray  # (2, 4, 3) front, rear plate corners


@functools.lru_cache(maxsize=1024)
def model_geometry(shape: VehicleShape) -> ModelGeometry:
    plates = plate_corners_vehicle(shape)
    return ModelGeometry(vertices_vehicle(shape), face_normals_vehicle(shape),
                         np.stack([plates["front"], plates["rear"]]))


def _padded_faces(faces: Sequence[Sequence[int]], width: int) -> np.ndarray:
    """Faces as an (F, width) index array, short ones padded by repeating their last
    vertex (a repeated vertex adds nothing to a shoelace sum)."""
    return np.array([list(f) + [f[-1]] * (width - len(f)) for f in faces])


KERNEL_INDEX = _padded_faces(KERNELS, 6)  # (11, 6)
KERNEL_CENTROID = np.zeros((N_KERNELS, 16))  # centroid_k = Σ_i A_ki V_i
for _k, _face in enumerate(KERNELS):
    KERNEL_CENTROID[_k, list(_face)] = 1.0 / len(_face)


def polygons_area_px(camera: Camera, polygons_world: np.ndarray, samples_per_edge: int = 8) -> np.ndarray:
    """Areas (px²) of the images of planar world polygons, distortion included.

    Parameters
    ----------
    polygons_world : (F, n, 3) corners in order (repeat the last corner to pad)

    The boundary is sampled densely when the lens distorts (it bends straight
    edges), projected, and the shoelace formula A = ½ |Σ (u_i v_{i+1} − u_{i+1} v_i)|
    applied.  0 for a polygon reaching behind the camera.
    """
    P = np.asarray(polygons_world, dtype=np.float64)
    if camera.has_distortion:
        s = np.linspace(0.0, 1.0, samples_per_edge, endpoint=False)[None, None, :, None]
        P = (P[:, :, None, :] + s * (np.roll(P, -1, axis=1) - P)[:, :, None, :]).reshape(P.shape[0], -1, 3)
    uv, z = camera.project(P)
    u, v = uv[..., 0], uv[..., 1]
    area = 0.5 * np.abs(np.sum(u * np.roll(v, -1, axis=1) - np.roll(u, -1, axis=1) * v, axis=1))
    return np.where(np.all(z > 1e-6, axis=1), area, 0.0)


def polygon_area_px(camera: Camera, polygon_world: np.ndarray, samples_per_edge: int = 8) -> float:
    """Area (px²) of one planar world polygon's image (see :func:`polygons_area_px`)."""
    return float(polygons_area_px(camera, np.asarray(polygon_world)[None], samples_per_edge)[0])


def local_box_corners(triangles: np.ndarray) -> np.ndarray:
    """(8, 3) corners of the axis-aligned box around (M, 3, 3) triangles."""
    pts = triangles.reshape(-1, 3)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])


def boxes_overlap(a: np.ndarray, b: np.ndarray, pad: float = BOX_PAD_PX) -> bool:
    return not (a[2] + pad < b[0] or b[2] + pad < a[0] or a[3] + pad < b[1] or b[3] + pad < a[1])


def mask_box(mask: np.ndarray) -> tuple[float, float, float, float] | None:
    """Box of a mask's pixels in OpenCV pixel coordinates: pixel i spans [i − ½, i + ½]."""
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(mask.any(axis=0))
    return (cols[0] - 0.5, rows[0] - 0.5, cols[-1] + 0.5, rows[-1] + 0.5)


def crop_of(box: np.ndarray, W: int, H: int, pad: float = BOX_PAD_PX) -> Crop | None:
    """Integer pixel window [x0, x1) × [y0, y1) holding a padded box, clipped to the image."""
    b = np.clip(np.asarray(box, dtype=np.float64), -1e6, 1e6)  # a box reaching behind the camera is infinite
    x0 = max(0, int(np.floor(b[0] - pad)))
    y0 = max(0, int(np.floor(b[1] - pad)))
    x1 = min(W, int(np.ceil(b[2] + pad)) + 1)
    y1 = min(H, int(np.ceil(b[3] + pad)) + 1)
    if x0 >= x1 or y0 >= y1:
        return None
    return x0, y0, x1, y1


def silhouette_superset(obj: ProjectedObject, crop: Crop, dilate_px: int = 2) -> np.ndarray:
    """A mask holding every pixel the object can cover, in ``crop``: its projected
    triangles filled by cv2 and dilated (cv2's fill rule and lens curvature differ
    from the GPU's by well under a pixel).  The whole crop when the object reaches
    behind the camera."""
    x0, y0, x1, y1 = crop
    if obj.triangles_uv is None:
        return np.ones((y1 - y0, x1 - x0), dtype=bool)
    mask = np.zeros((y1 - y0, x1 - x0), dtype=np.uint8)
    polys = np.round((obj.triangles_uv - [x0, y0]) * 16).astype(np.int32)
    cv2.fillPoly(mask, list(polys), 1, lineType=cv2.LINE_8, shift=4)
    k = 2 * dilate_px + 1
    return cv2.dilate(mask, np.ones((k, k), np.uint8)).astype(bool)


def disjoint_groups(ids: list[int], boxes: Mapping[int, np.ndarray]) -> list[list[int]]:
    """Greedy partition of vehicles into groups whose padded image boxes do not
    overlap: one render of a group gives each member's silhouette alone."""
    groups: list[list[int]] = []
    for i in ids:
        for g in groups:
            if not any(boxes_overlap(boxes[i], boxes[j]) for j in g):
                g.append(i)
                break
        else:
            groups.append([i])
    return groups
