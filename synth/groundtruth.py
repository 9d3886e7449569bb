"""Exact per-frame ground truth from the world state, the camera and the
rendered label buffers.  Pure numpy: no GL (the renderer hands in buffers).

Every field is computed from the scene geometry or counted from exact
(non-antialiased) segmentation buffers; nothing is estimated.  docs/ground-truth.md
defines each field, its frame and unit, and the occlusion rule.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

import cv2
import numpy as np

from .assets import PartCode
from .camera import Camera
from .raycast import segment_pair_hits
from .vehicle import KERNELS, N_KERNELS, Pose, VehicleShape, face_normals_vehicle, plate_corners_vehicle, \
    vertices_vehicle

__all__ = [
    "OCCLUSION_STATES", "NORMAL_MIN_VISIBLE_FRACTION", "occlusion_state", "SceneObject",
    "VehicleGT", "FrameGT", "frame_ground_truth", "polygon_area_px", "PART_PLATE_FRONT", "PART_PLATE_REAR",
]

OCCLUSION_STATES = ("normal", "partial", "total")
#: A vehicle is "normal" when at least this fraction of its in-image silhouette is visible.
NORMAL_MIN_VISIBLE_FRACTION = 0.9
#: Part codes of the plates in the renderer's part buffer.
PART_PLATE_FRONT = int(PartCode.PLATE_FRONT)
PART_PLATE_REAR = int(PartCode.PLATE_REAR)
#: Padding (px) of projected boxes when deciding what may overlap what.
_BOX_PAD_PX = 2.0


def occlusion_state(visible_px: int, amodal_px: int) -> str:
    """The ground-truth occlusion rule.

    total: no pixel visible; normal: visible_px / amodal_px ≥ 0.9; partial otherwise.
    Both counts are of pixels inside the image, so leaving the frame is not occlusion.
    """
    if amodal_px <= 0:
        raise ValueError("occlusion_state: the vehicle covers no pixel of the image")
    if visible_px == 0:
        return "total"
    if visible_px >= NORMAL_MIN_VISIBLE_FRACTION * amodal_px:
        return "normal"
    return "partial"


@dataclass(frozen=True)
class SceneObject:
    """Everything that can hide something: its world triangles and an owner key
    (a vehicle id ≥ 1, or 0 for static occluders)."""

    owner_id: int
    triangles_world: np.ndarray  # (M, 3, 3) metres


@dataclass(frozen=True)
class VehicleGT:
    id: int
    vehicle_type: str
    plate: str
    shape: VehicleShape
    pose: Pose
    speed_mps: float
    vertices_world: np.ndarray  # (16, 3) m
    vertices_image: np.ndarray  # (16, 2) px, distortion applied; NaN behind the camera
    vertex_depth_m: np.ndarray  # (16,) camera z
    vertex_visible: np.ndarray  # (16,) bool
    kernel_visible_fraction: np.ndarray  # (11,)
    bbox_visible: tuple[float, float, float, float] | None
    bbox_amodal: tuple[float, float, float, float] | None
    visible_px: int
    amodal_px: int
    occlusion: str
    occluded_by: tuple[int, ...]
    plate_corners_image: Mapping[str, np.ndarray]  # "front"/"rear" → (4, 2) px
    plate_visible_fraction: Mapping[str, float]

    @property
    def visible_fraction(self) -> float:
        return self.visible_px / self.amodal_px

    def to_json_dict(self) -> dict:
        def pts(a: np.ndarray, nd: int) -> list:
            rows = np.round(a, nd).tolist()
            if np.all(np.isfinite(a)):
                return rows
            return [[x if np.isfinite(x) else None for x in row] for row in rows]  # behind the camera

        return {
            "id": self.id,
            "type": self.vehicle_type,
            "plate": self.plate,
            "shape": {k: round(v, 6) for k, v in self.shape.as_dict().items()},
            "pose": {k: round(v, 6) for k, v in self.pose.as_dict().items()},
            "speed_mps": round(self.speed_mps, 6),
            "vertices_world": pts(self.vertices_world, 6),
            "vertices_image": pts(self.vertices_image, 4),
            "vertex_visible": [bool(b) for b in self.vertex_visible],
            "kernel_visible_fraction": np.round(self.kernel_visible_fraction, 6).tolist(),
            "bbox_visible": None if self.bbox_visible is None else list(self.bbox_visible),
            "bbox_amodal": None if self.bbox_amodal is None else list(self.bbox_amodal),
            "visible_px": self.visible_px,
            "amodal_px": self.amodal_px,
            "visible_fraction": round(self.visible_fraction, 6),
            "occlusion": self.occlusion,
            "occluded_by": list(self.occluded_by),
            "plate_corners_image": {
                side: {"corners": pts(self.plate_corners_image[side], 4),
                       "visible_fraction": round(self.plate_visible_fraction[side], 6)}
                for side in ("front", "rear")
            },
        }


@dataclass(frozen=True)
class FrameGT:
    frame: int
    time_s: float
    vehicles: tuple[VehicleGT, ...]

    def to_json_dict(self) -> dict:
        return {"frame": self.frame, "time_s": round(self.time_s, 9),
                "vehicles": [v.to_json_dict() for v in self.vehicles]}


@dataclass(frozen=True)
class _ModelGeometry:
    """What the ground truth needs of one shape, in the vehicle frame (computed once per shape)."""

    vertices: np.ndarray  # (16, 3)
    normals: np.ndarray  # (11, 3) outward kernel normals
    plates: np.ndarray  # (2, 4, 3) front, rear plate corners


@functools.lru_cache(maxsize=1024)
def _model_geometry(shape: VehicleShape) -> _ModelGeometry:
    plates = plate_corners_vehicle(shape)
    return _ModelGeometry(vertices_vehicle(shape), face_normals_vehicle(shape),
                          np.stack([plates["front"], plates["rear"]]))


def _padded_faces(faces: Sequence[Sequence[int]], width: int) -> np.ndarray:
    """Faces as an (F, width) index array, short ones padded by repeating their last
    vertex (a repeated vertex adds nothing to a shoelace sum)."""
    return np.array([list(f) + [f[-1]] * (width - len(f)) for f in faces])


_KERNEL_INDEX = _padded_faces(KERNELS, 6)  # (11, 6)
_KERNEL_CENTROID = np.zeros((N_KERNELS, 16))  # centroid_k = Σ_i A_ki V_i
for _k, _face in enumerate(KERNELS):
    _KERNEL_CENTROID[_k, list(_face)] = 1.0 / len(_face)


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


def _local_box_corners(triangles: np.ndarray) -> np.ndarray:
    """(8, 3) corners of the axis-aligned box around (M, 3, 3) triangles."""
    pts = triangles.reshape(-1, 3)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])


def _box_of(uv: np.ndarray) -> np.ndarray:
    return np.array([uv[:, 0].min(), uv[:, 1].min(), uv[:, 0].max(), uv[:, 1].max()])


def _boxes_overlap(a: np.ndarray, b: np.ndarray, pad: float = _BOX_PAD_PX) -> bool:
    return not (a[2] + pad < b[0] or b[2] + pad < a[0] or a[3] + pad < b[1] or b[3] + pad < a[1])


def _mask_box(mask: np.ndarray) -> tuple[float, float, float, float] | None:
    """Box of a mask's pixels in OpenCV pixel coordinates: pixel i spans [i − ½, i + ½]."""
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(mask.any(axis=0))
    return (cols[0] - 0.5, rows[0] - 0.5, cols[-1] + 0.5, rows[-1] + 0.5)


class _Projected:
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
        self._boxes: np.ndarray | None = None
        self._z_near: np.ndarray | None = None

    @property
    def triangle_z_min_m(self) -> np.ndarray:
        """(M,) nearest camera depth of each triangle (nothing farther can hide a point)."""
        if self._z_near is None:
            self._z_near = self._tri_z.min(axis=1)
        return self._z_near

    @property
    def triangles_uv(self) -> np.ndarray | None:
        return self._tri_uv if self._all_front else None

    @property
    def triangle_boxes_uv(self) -> np.ndarray:
        if self._boxes is None:
            boxes = np.concatenate([self._tri_uv.min(axis=1), self._tri_uv.max(axis=1)], axis=1)
            if not self._all_front:
                behind = np.all(self._tri_z <= 1e-6, axis=1)
                straddles = np.any(self._tri_z <= 1e-6, axis=1) & ~behind
                boxes[behind] = [np.inf, np.inf, -np.inf, -np.inf]
                boxes[straddles] = [-np.inf, -np.inf, np.inf, np.inf]
            self._boxes = boxes
        return self._boxes


def _project_object(camera: Camera, owner_id: int, triangles_world: np.ndarray,
                    projection: tuple[np.ndarray, np.ndarray] | None = None) -> _Projected:
    uv, z = projection if projection is not None else camera.project(triangles_world.reshape(-1, 3))
    return _Projected(owner_id, triangles_world, uv, z)


def _crop_of(box: np.ndarray, W: int, H: int, pad: float = _BOX_PAD_PX) -> tuple[int, int, int, int] | None:
    """Integer pixel window [x0, x1) × [y0, y1) holding a padded box, clipped to the image."""
    b = np.clip(np.asarray(box, dtype=np.float64), -1e6, 1e6)  # a box reaching behind the camera is infinite
    x0 = max(0, int(np.floor(b[0] - pad)))
    y0 = max(0, int(np.floor(b[1] - pad)))
    x1 = min(W, int(np.ceil(b[2] + pad)) + 1)
    y1 = min(H, int(np.ceil(b[3] + pad)) + 1)
    if x0 >= x1 or y0 >= y1:
        return None
    return x0, y0, x1, y1


def _silhouette_superset(obj: _Projected, crop: tuple[int, int, int, int], dilate_px: int = 2) -> np.ndarray:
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


def _disjoint_groups(ids: list[int], boxes: Mapping[int, np.ndarray]) -> list[list[int]]:
    """Greedy partition of vehicles into groups whose padded image boxes do not
    overlap: one render of a group gives each member's silhouette alone."""
    groups: list[list[int]] = []
    for i in ids:
        for g in groups:
            if not any(_boxes_overlap(boxes[i], boxes[j]) for j in g):
                g.append(i)
                break
        else:
            groups.append([i])
    return groups


def frame_ground_truth(
    frame: int,
    time_s: float,
    vehicles: Sequence,  # synth.world.VehicleState
    vehicle_triangles_local: Mapping[int, np.ndarray],
    static_objects: Sequence[_Projected],
    camera: Camera,
    vehicle_id_px: np.ndarray,
    part_px: np.ndarray,
    render_ids: Callable[[Sequence[int]], np.ndarray],
    self_blockers: Mapping[int, int] | None = None,
) -> FrameGT:
    """Ground truth of one frame.

    Parameters
    ----------
    vehicles : the vehicles present in the world (``VehicleState``: id, shape, pose …)
    vehicle_triangles_local : id → (M, 3, 3) triangles of everything drawn for the
        vehicle (body, wheels, plates), vehicle frame, metres
    static_objects : :func:`project_static` of the static occluders (once per run)
    camera : the output camera (distortion included)
    vehicle_id_px : (H, W) uint16 rendered vehicle ids (0 = none), in the output image
    part_px : (H, W) uint8 rendered part codes (kernel k+1, plates 12/13, occluder 30 …)
    render_ids : ids → (H, W) uint16 id image of those vehicles drawn with nothing
        else; called with groups whose image boxes do not overlap, and only for
        vehicles that something may really hide
    self_blockers : id → how many leading triangles of ``vehicle_triangles_local[id]``
        can hide the vehicle's own vertices (default: all of them)

    Returns
    -------
    FrameGT with one entry per vehicle whose silhouette covers a pixel of the image.
    """
    H, W = camera.height, camera.width
    C_world = camera.center_world
    # Pixels of each (vehicle, part), counted in the vehicle's crop (it covers no pixel outside)
    n_parts = 32
    part_counts: dict[int, np.ndarray] = {}

    # Cull vehicles far from the view by their box corners (pinhole, image grown by
    # half its size on each side: generous for any lens the remap accepts), then
    # project all drawn triangles of the rest at once.
    near_view = []
    if vehicles:
        corners_local = np.stack([_local_box_corners(vehicle_triangles_local[v.id]) for v in vehicles])  # (n, 8, 3)
        Ts = np.stack([v.pose.T_world_from_vehicle() for v in vehicles])
        corners = np.einsum("nij,nkj->nki", Ts[:, :3, :3], corners_local) + Ts[:, None, :3, 3]
        uv_c, z_c = camera.project(corners, distort=False)
        front = z_c > 1e-6
        uv_c = np.where(front[..., None], uv_c, 0.0)  # only boxes wholly in front are judged by their image
        outside = (uv_c[..., 0].max(axis=1) < -W / 2) | (uv_c[..., 0].min(axis=1) > 1.5 * W) \
            | (uv_c[..., 1].max(axis=1) < -H / 2) | (uv_c[..., 1].min(axis=1) > 1.5 * H)
        # keep: some corner in front, and not (all in front and off the grown image)
        keep = front.any(axis=1) & ~(front.all(axis=1) & outside)
        near_view = [v for v, k in zip(vehicles, keep) if k]
    tri_world = []
    for v in near_view:
        T = v.pose.T_world_from_vehicle()
        tri = vehicle_triangles_local[v.id]
        tri_world.append((tri.reshape(-1, 3) @ T[:3, :3].T + T[:3, 3]).reshape(tri.shape))
    projected: dict[int, _Projected] = {}
    if near_view:
        uv_all, z_all = camera.project(np.concatenate(tri_world).reshape(-1, 3))
        start = 0
        for v, tri_w in zip(near_view, tri_world):
            n = tri_w.shape[0] * 3
            projected[v.id] = _project_object(camera, v.id, tri_w, (uv_all[start:start + n], z_all[start:start + n]))
            start += n
    image_box = np.array([-0.5, -0.5, W - 0.5, H - 0.5])
    # what can hide something: objects reaching in front of the camera
    others_all = [o for o in list(projected.values()) + list(static_objects) if o.z_max_m > 1e-6]

    # Pass 1: which vehicles are in view, and which may be hidden by something.
    in_view: list = []
    crops: dict[int, tuple[int, int, int, int]] = {}
    candidates: dict[int, list[_Projected]] = {}
    needs_amodal: list[int] = []
    for v in near_view:
        me = projected[v.id]
        crop = _crop_of(me.box_px, W, H) if me.z_max_m > 1e-6 and _boxes_overlap(me.box_px, image_box, 0.0) else None
        if crop is None:
            continue
        in_view.append(v)
        crops[v.id] = crop
        x0, y0, x1, y1 = crop
        own = vehicle_id_px[y0:y1, x0:x1] == v.id
        part_counts[v.id] = np.bincount(part_px[y0:y1, x0:x1][own], minlength=n_parts)
        occ = [o for o in others_all if o is not me and o.z_min_m < me.z_max_m and _boxes_overlap(o.box_px, me.box_px)]
        candidates[v.id] = occ
        if part_counts[v.id].sum() == 0:
            needs_amodal.append(v.id)
            continue
        if not occ:
            continue  # nothing can be in front: the visible silhouette is the amodal one
        # Hidden somewhere only if a nearer candidate shows pixels where this vehicle can be.
        x0, y0, x1, y1 = crop
        vid_c = vehicle_id_px[y0:y1, x0:x1]
        near_ids = [o.owner_id for o in occ if o.owner_id > 0]
        shown = np.isin(vid_c, near_ids) if near_ids else np.zeros(vid_c.shape, bool)
        if any(o.owner_id == 0 for o in occ):
            shown |= part_px[y0:y1, x0:x1] == PartCode.OCCLUDER
        if shown.any() and (shown & _silhouette_superset(me, crop)).any():
            needs_amodal.append(v.id)

    # Pass 2: amodal silhouettes, several vehicles per render where their boxes are apart.
    amodal_masks: dict[int, np.ndarray] = {}
    for group in _disjoint_groups(needs_amodal, {i: projected[i].box_px for i in needs_amodal}):
        ids_img = render_ids(group)
        for i in group:
            x0, y0, x1, y1 = crops[i]
            amodal_masks[i] = ids_img[y0:y1, x0:x1] == i

    # Pass 3: every field of every vehicle in view.  Masks per vehicle; the geometry
    # (vertices, plates, faces, ray tests) batched over all of them.
    kept = []
    for v in in_view:
        x0, y0, x1, y1 = crops[v.id]
        visible = vehicle_id_px[y0:y1, x0:x1] == v.id
        visible_px = int(part_counts[v.id].sum())
        amodal = amodal_masks.get(v.id)
        amodal_px = int(np.count_nonzero(amodal)) if amodal is not None else visible_px
        if amodal_px == 0:
            continue
        occluded_by: tuple[int, ...] = ()
        if amodal is not None and visible_px < amodal_px:
            hidden_ids = vehicle_id_px[y0:y1, x0:x1][amodal & ~visible]
            occluded_by = tuple(sorted(int(i) for i in np.unique(hidden_ids)))  # 0: something static
        kept.append((v, visible, visible_px, amodal, amodal_px, occluded_by))
    if not kept:
        return FrameGT(frame=frame, time_s=time_s, vehicles=())
    n = len(kept)
    geos = [_model_geometry(k[0].shape) for k in kept]
    Ts = np.stack([k[0].pose.T_world_from_vehicle() for k in kept])
    R_wv, t_wv = Ts[:, :3, :3], Ts[:, :3, 3]
    # x_w = R x_v + t, for the 16 vertices and the 8 plate corners of every vehicle
    local = np.stack([np.concatenate([g.vertices, g.plates.reshape(-1, 3)]) for g in geos])  # (n, 24, 3)
    pts_w = np.einsum("nij,nkj->nki", R_wv, local) + t_wv[:, None, :]
    uv_all, z_all = camera.project(pts_w)
    V_w, uv, z = pts_w[:, :16], uv_all[:, :16], z_all[:, :16]
    plates_w = pts_w[:, 16:].reshape(n, 2, 4, 3)
    in_image = (z > 1e-6) & (uv[..., 0] >= -0.5) & (uv[..., 0] < W - 0.5) & (uv[..., 1] >= -0.5) \
        & (uv[..., 1] < H - 0.5) & np.all(np.isfinite(uv), axis=-1)

    # Exact vertex visibility: the segment camera → vertex must cross no triangle of
    # this vehicle (self-occlusion) or of anything whose box holds the vertex and
    # reaches nearer.  Candidate (vertex, triangle) pairs are gathered per vehicle
    # (image-box prefilter), then every pair of the frame is tested at once.
    pair_vertex, pair_ends, pair_tris = [], [], []
    for j, (v, *_rest) in enumerate(kept):
        idx = np.flatnonzero(in_image[j])
        if idx.size == 0:
            continue
        u_i, v_i = uv[j, idx, 0], uv[j, idx, 1]
        me = projected[v.id]
        n_self = len(me.triangles_world) if self_blockers is None else self_blockers.get(v.id, len(me.triangles_world))
        blockers = [me]
        for o in candidates[v.id]:
            if o.z_min_m < z[j, idx].max() and np.any(
                    (u_i >= o.box_px[0] - _BOX_PAD_PX) & (u_i <= o.box_px[2] + _BOX_PAD_PX)
                    & (v_i >= o.box_px[1] - _BOX_PAD_PX) & (v_i <= o.box_px[3] + _BOX_PAD_PX)):
                blockers.append(o)
        boxes = np.concatenate([me.triangle_boxes_uv[:n_self]] + [o.triangle_boxes_uv for o in blockers[1:]])
        z_near = np.concatenate([me.triangle_z_min_m[:n_self]] + [o.triangle_z_min_m for o in blockers[1:]])
        cand = (u_i[:, None] >= boxes[:, 0] - _BOX_PAD_PX) & (u_i[:, None] <= boxes[:, 2] + _BOX_PAD_PX) \
            & (v_i[:, None] >= boxes[:, 1] - _BOX_PAD_PX) & (v_i[:, None] <= boxes[:, 3] + _BOX_PAD_PX) \
            & (z_near < z[j, idx][:, None])
        ti, mi = np.nonzero(cand)
        if ti.size:
            tris = np.concatenate([me.triangles_world[:n_self]] + [o.triangles_world for o in blockers[1:]])
            pair_vertex.append(j * 16 + idx[ti])
            pair_ends.append(V_w[j, idx[ti]])
            pair_tris.append(tris[mi])
    blocked = np.zeros(n * 16, dtype=bool)
    if pair_vertex:
        flat = np.concatenate(pair_vertex)
        hit = segment_pair_hits(C_world, np.concatenate(pair_ends), np.concatenate(pair_tris))
        blocked[flat[hit]] = True
    vertex_visible = in_image & ~blocked.reshape(n, 16)

    # Kernel and plate visibility: visible pixels of the face / area of its image,
    # 0 for a face turned away from the camera.  Plates face ±x of the vehicle.
    normals_w = np.einsum("nij,nkj->nki", R_wv, np.stack([g.normals for g in geos]))
    kernel_facing = np.einsum("nkj,nkj->nk", normals_w, C_world - _KERNEL_CENTROID @ V_w) > 0
    plate_normals = R_wv[:, :, 0][:, None, :] * np.array([1.0, -1.0])[None, :, None]
    plate_facing = np.einsum("nkj,nkj->nk", plate_normals, C_world - plates_w.mean(axis=2)) > 0
    plates_padded = np.concatenate([plates_w, plates_w[:, :, -1:].repeat(2, axis=2)], axis=2)  # (n, 2, 6, 3)
    polys = np.concatenate([V_w[:, _KERNEL_INDEX], plates_padded], axis=1)  # (n, 13, 6, 3)
    areas = polygons_area_px(camera, polys.reshape(-1, 6, 3)).reshape(n, 13)
    face_px = np.stack([part_counts[k[0].id] for k in kept])[:, list(range(1, N_KERNELS + 1))
                                                               + [PART_PLATE_FRONT, PART_PLATE_REAR]]
    facing = np.concatenate([kernel_facing, plate_facing], axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        fractions = np.where(facing & (areas > 0), np.minimum(1.0, face_px / areas), 0.0)

    out: list[VehicleGT] = []
    for j, (v, visible, visible_px, amodal, amodal_px, occluded_by) in enumerate(kept):
        x0, y0 = crops[v.id][:2]

        def box(mask: np.ndarray) -> tuple[float, float, float, float] | None:
            b = _mask_box(mask)
            return None if b is None else (b[0] + x0, b[1] + y0, b[2] + x0, b[3] + y0)

        out.append(VehicleGT(
            id=v.id, vehicle_type=v.vehicle_type, plate=v.plate_text, shape=v.shape, pose=v.pose,
            speed_mps=float(v.speed_mps), vertices_world=V_w[j], vertices_image=uv[j], vertex_depth_m=z[j],
            vertex_visible=vertex_visible[j], kernel_visible_fraction=fractions[j, :N_KERNELS],
            bbox_visible=box(visible) if visible_px else None,
            bbox_amodal=box(amodal) if amodal is not None else box(visible),
            visible_px=visible_px, amodal_px=amodal_px, occlusion=occlusion_state(visible_px, amodal_px),
            occluded_by=occluded_by,
            plate_corners_image={"front": uv_all[j, 16:20], "rear": uv_all[j, 20:24]},
            plate_visible_fraction={"front": float(fractions[j, 11]), "rear": float(fractions[j, 12])},
        ))
    return FrameGT(frame=frame, time_s=time_s, vehicles=tuple(out))


def project_static(camera: Camera, objects: Sequence[SceneObject]) -> list[_Projected]:
    """Project the static occluders once per run, for :func:`frame_ground_truth`."""
    return [_project_object(camera, o.owner_id, o.triangles_world) for o in objects]
