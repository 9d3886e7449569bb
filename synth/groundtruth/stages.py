"""The ground truth of one frame in named stages (docs/architecture.md, "Ground
truth in stages"):

1. :func:`frame_geometry` — cull the vehicles far from the view, project the rest;
2. :func:`occlusion_candidates` — which vehicles are in view, what may hide each;
3. :func:`amodal_masks` and :func:`silhouettes` — the unhidden silhouettes of the
   vehicles something may hide, then every vehicle's visible and amodal counts;
4. :func:`model_points` — the 16 vertices and 8 plate corners, world and image;
5. :func:`vertex_visibility` — the exact ray tests;
6. :func:`face_visibility` — visible pixels over projected area of each face;
7. :func:`assemble` — the :class:`VehicleGT` records.

:func:`frame_ground_truth` runs them in that order.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

import numpy as np

from ..assets import PartCode
from ..camera import Camera
from ..raycast import segment_pair_hits
from ..vehicle import N_KERNELS
from .projection import (BOX_PAD_PX, KERNEL_CENTROID, KERNEL_INDEX, Crop, ProjectedObject, boxes_overlap, crop_of,
                         disjoint_groups, local_box_corners, mask_box, model_geometry, polygons_area_px,
                         project_object, silhouette_superset)
from .records import PART_PLATE_FRONT, PART_PLATE_REAR, FrameGT, VehicleGT, occlusion_state

__all__ = ["LabelBuffers", "FrameGeometry", "VehicleInView", "Silhouette", "ModelPoints", "frame_geometry",
           "occlusion_candidates", "amodal_masks", "silhouettes", "model_points", "vertex_visibility",
           "face_visibility", "assemble", "frame_ground_truth"]

#: Part codes counted per vehicle (kernel k + 1, plates, wheel, occluder ... all below 32).
N_PART_CODES = 32
#: Model vertices per vehicle.
N_VERTICES = 16


@dataclass(frozen=True)
class LabelBuffers:
    """The exact (non-antialiased) label buffers of the frame, in the output image."""

    vehicle_id_px: np.ndarray  # (H, W) uint16 vehicle ids, 0 = none
    part_px: np.ndarray  # (H, W) uint8 part codes (kernel k+1, plates 12/13, occluder 30 …)


@dataclass(frozen=True)
class FrameGeometry:
    """Stage 1: the vehicles near the view (input order) and every one's projection."""

    near_view: tuple  # synth.world.VehicleState
    projected: Mapping[int, ProjectedObject]  # vehicle id → its drawn triangles projected


@dataclass(frozen=True)
class VehicleInView:
    """Stage 2: a vehicle whose image box meets the image."""

    vehicle: object  # synth.world.VehicleState
    projected: ProjectedObject
    crop: Crop  # the image window holding all its pixels
    part_counts: np.ndarray  # (N_PART_CODES,) its visible pixels per part code
    candidates: tuple[ProjectedObject, ...]  # what may be in front of it (box overlap, nearer)
    needs_amodal: bool  # something may really hide it: its silhouette must be drawn alone


@dataclass(frozen=True)
class Silhouette:
    """Stage 3: a vehicle covering at least one pixel, with nothing in front or not."""

    view: VehicleInView
    visible: np.ndarray  # bool, in the crop
    visible_px: int
    amodal: np.ndarray | None  # bool, in the crop; None: the visible mask is the amodal one
    amodal_px: int
    occluded_by: tuple[int, ...]  # ids of what hides part of it; 0 = something static


@dataclass(frozen=True)
class ModelPoints:
    """Stage 4: the model points of the n vehicles kept, world and image."""

    R_world_from_vehicle: np.ndarray  # (n, 3, 3)
    vertices_world: np.ndarray  # (n, 16, 3) m
    vertices_uv: np.ndarray  # (n, 16, 2) px, distortion applied
    vertex_depth_m: np.ndarray  # (n, 16) camera z
    plates_world: np.ndarray  # (n, 2, 4, 3) front, rear corners
    plates_uv: np.ndarray  # (n, 8, 2) px, front corners then rear
    in_image: np.ndarray  # (n, 16) bool: in front of the camera and inside the image


def _near_view(camera: Camera, vehicles: Sequence, triangles_local: Mapping[int, np.ndarray]) -> list:
    """Vehicles not far from the view, judged by their box corners (pinhole, image
    grown by half its size on each side: generous for any lens the remap accepts)."""
    if not vehicles:
        return []
    W, H = camera.width, camera.height
    corners_local = np.stack([local_box_corners(triangles_local[v.id]) for v in vehicles])  # (n, 8, 3)
    Ts = np.stack([v.pose.T_world_from_vehicle() for v in vehicles])
    corners = np.einsum("nij,nkj->nki", Ts[:, :3, :3], corners_local) + Ts[:, None, :3, 3]
    uv_c, z_c = camera.project(corners, distort=False)
    front = z_c > 1e-6
    uv_c = np.where(front[..., None], uv_c, 0.0)  # only boxes wholly in front are judged by their image
    outside = (uv_c[..., 0].max(axis=1) < -W / 2) | (uv_c[..., 0].min(axis=1) > 1.5 * W) \
        | (uv_c[..., 1].max(axis=1) < -H / 2) | (uv_c[..., 1].min(axis=1) > 1.5 * H)
    # keep: some corner in front, and not (all in front and off the grown image)
    keep = front.any(axis=1) & ~(front.all(axis=1) & outside)
    return [v for v, k in zip(vehicles, keep) if k]


def frame_geometry(camera: Camera, vehicles: Sequence, triangles_local: Mapping[int, np.ndarray]) -> FrameGeometry:
    """Stage 1: cull, then project all drawn triangles of the vehicles near the view at once."""
    near_view = _near_view(camera, vehicles, triangles_local)
    tri_world = []
    for v in near_view:
        T = v.pose.T_world_from_vehicle()
        tri = triangles_local[v.id]
        # x_w = R x_v + t
        tri_world.append((tri.reshape(-1, 3) @ T[:3, :3].T + T[:3, 3]).reshape(tri.shape))
    projected: dict[int, ProjectedObject] = {}
    if near_view:
        uv_all, z_all = camera.project(np.concatenate(tri_world).reshape(-1, 3))
        start = 0
        for v, tri_w in zip(near_view, tri_world):
            n = tri_w.shape[0] * 3
            projected[v.id] = project_object(camera, v.id, tri_w, (uv_all[start:start + n], z_all[start:start + n]))
            start += n
    return FrameGeometry(tuple(near_view), projected)


def _may_be_hidden(me: ProjectedObject, crop: Crop, candidates: Sequence[ProjectedObject],
                   buffers: LabelBuffers) -> bool:
    """Hidden somewhere only if a nearer candidate shows pixels where this vehicle can be."""
    x0, y0, x1, y1 = crop
    vid_c = buffers.vehicle_id_px[y0:y1, x0:x1]
    near_ids = [o.owner_id for o in candidates if o.owner_id > 0]
    shown = np.isin(vid_c, near_ids) if near_ids else np.zeros(vid_c.shape, bool)
    if any(o.owner_id == 0 for o in candidates):
        shown |= buffers.part_px[y0:y1, x0:x1] == PartCode.OCCLUDER
    return bool(shown.any() and (shown & silhouette_superset(me, crop)).any())


def occlusion_candidates(camera: Camera, geometry: FrameGeometry, static_objects: Sequence[ProjectedObject],
                         buffers: LabelBuffers) -> list[VehicleInView]:
    """Stage 2: the vehicles in view, each one's visible part counts, what may be in
    front of it (image boxes overlap, reaching nearer) and whether it needs an amodal pass."""
    W, H = camera.width, camera.height
    image_box = np.array([-0.5, -0.5, W - 0.5, H - 0.5])
    # what can hide something: objects reaching in front of the camera
    others_all = [o for o in list(geometry.projected.values()) + list(static_objects) if o.z_max_m > 1e-6]
    out = []
    for v in geometry.near_view:
        me = geometry.projected[v.id]
        crop = crop_of(me.box_px, W, H) if me.z_max_m > 1e-6 and boxes_overlap(me.box_px, image_box, 0.0) else None
        if crop is None:
            continue
        x0, y0, x1, y1 = crop
        own = buffers.vehicle_id_px[y0:y1, x0:x1] == v.id
        counts = np.bincount(buffers.part_px[y0:y1, x0:x1][own], minlength=N_PART_CODES)
        occ = tuple(o for o in others_all if o is not me and o.z_min_m < me.z_max_m
                    and boxes_overlap(o.box_px, me.box_px))
        # no pixel shown: drawn alone to find its silhouette; no candidate: the visible one is amodal
        needs = counts.sum() == 0 or (bool(occ) and _may_be_hidden(me, crop, occ, buffers))
        out.append(VehicleInView(v, me, crop, counts, occ, bool(needs)))
    return out


def amodal_masks(in_view: Sequence[VehicleInView],
                 render_ids: Callable[[Sequence[int]], np.ndarray]) -> dict[int, np.ndarray]:
    """Stage 3a: id → bool mask (in its crop) of the vehicle drawn with nothing in
    front, for those that need it; several vehicles per render where their boxes are apart."""
    need = {w.vehicle.id: w for w in in_view if w.needs_amodal}
    masks: dict[int, np.ndarray] = {}
    for group in disjoint_groups(list(need), {i: w.projected.box_px for i, w in need.items()}):
        ids_img = render_ids(group)
        for i in group:
            x0, y0, x1, y1 = need[i].crop
            masks[i] = ids_img[y0:y1, x0:x1] == i
    return masks


def silhouettes(in_view: Sequence[VehicleInView], amodal: Mapping[int, np.ndarray],
                buffers: LabelBuffers) -> list[Silhouette]:
    """Stage 3b: visible and amodal masks and counts, and what hides each vehicle;
    a vehicle that covers no pixel of the image is dropped."""
    out = []
    for w in in_view:
        x0, y0, x1, y1 = w.crop
        vid_c = buffers.vehicle_id_px[y0:y1, x0:x1]
        visible = vid_c == w.vehicle.id
        visible_px = int(w.part_counts.sum())
        mask = amodal.get(w.vehicle.id)
        amodal_px = int(np.count_nonzero(mask)) if mask is not None else visible_px
        if amodal_px == 0:
            continue
        occluded_by: tuple[int, ...] = ()
        if mask is not None and visible_px < amodal_px:
            hidden_ids = vid_c[mask & ~visible]
            occluded_by = tuple(sorted(int(i) for i in np.unique(hidden_ids)))  # 0: something static
        out.append(Silhouette(w, visible, visible_px, mask, amodal_px, occluded_by))
    return out


def model_points(camera: Camera, kept: Sequence[Silhouette]) -> ModelPoints:
    """Stage 4: the 16 vertices and 8 plate corners of every vehicle kept, batched."""
    W, H = camera.width, camera.height
    n = len(kept)
    geos = [model_geometry(s.view.vehicle.shape) for s in kept]
    Ts = np.stack([s.view.vehicle.pose.T_world_from_vehicle() for s in kept])
    R_wv, t_wv = Ts[:, :3, :3], Ts[:, :3, 3]
    # x_w = R x_v + t, for the 16 vertices and the 8 plate corners of every vehicle
    local = np.stack([np.concatenate([g.vertices, g.plates.reshape(-1, 3)]) for g in geos])  # (n, 24, 3)
    pts_w = np.einsum("nij,nkj->nki", R_wv, local) + t_wv[:, None, :]
    uv_all, z_all = camera.project(pts_w)
    uv, z = uv_all[:, :N_VERTICES], z_all[:, :N_VERTICES]
    in_image = (z > 1e-6) & (uv[..., 0] >= -0.5) & (uv[..., 0] < W - 0.5) & (uv[..., 1] >= -0.5) \
        & (uv[..., 1] < H - 0.5) & np.all(np.isfinite(uv), axis=-1)
    return ModelPoints(R_wv, pts_w[:, :N_VERTICES], uv, z, pts_w[:, N_VERTICES:].reshape(n, 2, 4, 3),
                       uv_all[:, N_VERTICES:], in_image)


def _vertex_triangle_pairs(j: int, view: VehicleInView, points: ModelPoints, n_self: int):
    """Vehicle j's candidate (vertex, triangle) pairs: the triangle's image box
    holds the vertex's image and reaches nearer than it.  Blockers: its own first
    ``n_self`` triangles and every candidate whose box holds one of its vertices.
    Returns (flat vertex indices, segment ends, triangles) or None."""
    idx = np.flatnonzero(points.in_image[j])
    if idx.size == 0:
        return None
    u_i, v_i = points.vertices_uv[j, idx, 0], points.vertices_uv[j, idx, 1]
    z_i = points.vertex_depth_m[j, idx]
    me, p = view.projected, BOX_PAD_PX
    blockers = [o for o in view.candidates if o.z_min_m < z_i.max() and np.any(
        (u_i >= o.box_px[0] - p) & (u_i <= o.box_px[2] + p) & (v_i >= o.box_px[1] - p) & (v_i <= o.box_px[3] + p))]
    boxes = np.concatenate([me.triangle_boxes_uv[:n_self]] + [o.triangle_boxes_uv for o in blockers])
    z_near = np.concatenate([me.triangle_z_min_m[:n_self]] + [o.triangle_z_min_m for o in blockers])
    cand = (u_i[:, None] >= boxes[:, 0] - p) & (u_i[:, None] <= boxes[:, 2] + p) \
        & (v_i[:, None] >= boxes[:, 1] - p) & (v_i[:, None] <= boxes[:, 3] + p) & (z_near < z_i[:, None])
    ti, mi = np.nonzero(cand)
    if not ti.size:
        return None
    tris = np.concatenate([me.triangles_world[:n_self]] + [o.triangles_world for o in blockers])
    return j * N_VERTICES + idx[ti], points.vertices_world[j, idx[ti]], tris[mi]


def vertex_visibility(camera: Camera, kept: Sequence[Silhouette], points: ModelPoints,
                      self_blockers: Mapping[int, int] | None = None) -> np.ndarray:
    """Stage 5: (n, 16) bool — in the image and not hidden by anything, its own body
    included.  The segment camera → vertex must cross no triangle of this vehicle
    (its first ``self_blockers[id]`` ones; default all) or of anything whose box holds
    the vertex and reaches nearer; every candidate pair of the frame is tested at once
    (Möller–Trumbore, synth.raycast)."""
    pairs = []
    for j, s in enumerate(kept):
        me = s.view.projected
        n_all = len(me.triangles_world)
        n_self = n_all if self_blockers is None else self_blockers.get(s.view.vehicle.id, n_all)
        found = _vertex_triangle_pairs(j, s.view, points, n_self)
        if found is not None:
            pairs.append(found)
    blocked = np.zeros(len(kept) * N_VERTICES, dtype=bool)
    if pairs:
        flat = np.concatenate([q[0] for q in pairs])
        hit = segment_pair_hits(camera.center_world, np.concatenate([q[1] for q in pairs]),
                                np.concatenate([q[2] for q in pairs]))
        blocked[flat[hit]] = True
    return points.in_image & ~blocked.reshape(len(kept), N_VERTICES)


def face_visibility(camera: Camera, kept: Sequence[Silhouette], points: ModelPoints) -> np.ndarray:
    """Stage 6: (n, 13) — K1..K11, front plate, rear plate: visible pixels of the face
    ÷ the area of its image, capped at 1; 0 for a face turned away from the camera."""
    n, C_world = len(kept), camera.center_world
    R_wv, V_w, plates_w = points.R_world_from_vehicle, points.vertices_world, points.plates_world
    normals_w = np.einsum("nij,nkj->nki", R_wv, np.stack([model_geometry(s.view.vehicle.shape).normals
                                                          for s in kept]))
    # facing the camera: n · (C − centroid) > 0; plates face ±x of the vehicle
    kernel_facing = np.einsum("nkj,nkj->nk", normals_w, C_world - KERNEL_CENTROID @ V_w) > 0
    plate_normals = R_wv[:, :, 0][:, None, :] * np.array([1.0, -1.0])[None, :, None]
    plate_facing = np.einsum("nkj,nkj->nk", plate_normals, C_world - plates_w.mean(axis=2)) > 0
    plates_padded = np.concatenate([plates_w, plates_w[:, :, -1:].repeat(2, axis=2)], axis=2)  # (n, 2, 6, 3)
    polys = np.concatenate([V_w[:, KERNEL_INDEX], plates_padded], axis=1)  # (n, 13, 6, 3)
    areas = polygons_area_px(camera, polys.reshape(-1, 6, 3)).reshape(n, 13)
    face_px = np.stack([s.view.part_counts for s in kept])[:, list(range(1, N_KERNELS + 1))
                                                           + [PART_PLATE_FRONT, PART_PLATE_REAR]]
    facing = np.concatenate([kernel_facing, plate_facing], axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(facing & (areas > 0), np.minimum(1.0, face_px / areas), 0.0)


def _crop_box(mask: np.ndarray, crop: Crop) -> tuple[float, float, float, float] | None:
    """:func:`mask_box` of a mask given in ``crop``, in image pixels."""
    b = mask_box(mask)
    x0, y0 = crop[:2]
    return None if b is None else (b[0] + x0, b[1] + y0, b[2] + x0, b[3] + y0)


def assemble(kept: Sequence[Silhouette], points: ModelPoints, vertex_visible: np.ndarray,
             fractions: np.ndarray) -> tuple[VehicleGT, ...]:
    """Stage 7: one :class:`VehicleGT` per vehicle kept."""
    out = []
    for j, s in enumerate(kept):
        v, crop = s.view.vehicle, s.view.crop
        out.append(VehicleGT(
            id=v.id, vehicle_type=v.vehicle_type, plate=v.plate_text, shape=v.shape, pose=v.pose,
            speed_mps=float(v.speed_mps), vertices_world=points.vertices_world[j], vertices_image=points.vertices_uv[j],
            vertex_depth_m=points.vertex_depth_m[j], vertex_visible=vertex_visible[j],
            kernel_visible_fraction=fractions[j, :N_KERNELS],
            bbox_visible=_crop_box(s.visible, crop) if s.visible_px else None,
            bbox_amodal=_crop_box(s.amodal, crop) if s.amodal is not None else _crop_box(s.visible, crop),
            visible_px=s.visible_px, amodal_px=s.amodal_px, occlusion=occlusion_state(s.visible_px, s.amodal_px),
            occluded_by=s.occluded_by,
            plate_corners_image={"front": points.plates_uv[j, :4], "rear": points.plates_uv[j, 4:]},
            plate_visible_fraction={"front": float(fractions[j, 11]), "rear": float(fractions[j, 12])},
        ))
    return tuple(out)


def frame_ground_truth(
    frame: int,
    time_s: float,
    vehicles: Sequence,  # synth.world.VehicleState
    vehicle_triangles_local: Mapping[int, np.ndarray],
    static_objects: Sequence[ProjectedObject],
    camera: Camera,
    vehicle_id_px: np.ndarray,
    part_px: np.ndarray,
    render_ids: Callable[[Sequence[int]], np.ndarray],
    self_blockers: Mapping[int, int] | None = None,
    record_camera: bool = False,
) -> FrameGT:
    """Ground truth of one frame: the stages of this module in order.

    Parameters
    ----------
    vehicles : the vehicles present in the world (``VehicleState``: id, shape, pose …)
    vehicle_triangles_local : id → (M, 3, 3) triangles of everything drawn for the
        vehicle (body, wheels, plates), vehicle frame, metres
    static_objects : :func:`project_static` of the static occluders (once per run; per frame for a moving camera)
    camera : the output camera of this frame (distortion included)
    vehicle_id_px : (H, W) uint16 rendered vehicle ids (0 = none), in the output image
    part_px : (H, W) uint8 rendered part codes (kernel k+1, plates 12/13, occluder 30 …)
    render_ids : ids → (H, W) uint16 id image of those vehicles drawn with nothing
        else; called with groups whose image boxes do not overlap, and only for
        vehicles that something may really hide
    self_blockers : id → how many leading triangles of ``vehicle_triangles_local[id]``
        can hide the vehicle's own vertices (default: all of them)
    record_camera : keep ``camera`` in the record (a moving camera's frame)

    Returns
    -------
    FrameGT with one entry per vehicle whose silhouette covers a pixel of the image.
    """
    buffers = LabelBuffers(vehicle_id_px, part_px)
    geometry = frame_geometry(camera, vehicles, vehicle_triangles_local)
    in_view = occlusion_candidates(camera, geometry, static_objects, buffers)
    kept = silhouettes(in_view, amodal_masks(in_view, render_ids), buffers)
    cam = camera if record_camera else None
    if not kept:
        return FrameGT(frame=frame, time_s=time_s, vehicles=(), camera=cam)
    points = model_points(camera, kept)
    vertex_visible = vertex_visibility(camera, kept, points, self_blockers)
    fractions = face_visibility(camera, kept, points)
    return FrameGT(frame=frame, time_s=time_s, vehicles=assemble(kept, points, vertex_visible, fractions), camera=cam)
