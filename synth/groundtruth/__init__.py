"""Exact per-frame ground truth from the world state, the camera and the
rendered label buffers.  Pure numpy: no GL (the renderer hands in buffers).

Every field is computed from the scene geometry or counted from exact
(non-antialiased) segmentation buffers; nothing is estimated.  docs/ground-truth.md
defines each field, its frame and unit, and the occlusion rule;
docs/architecture.md ("Ground truth in stages") the stages.

================  =================================================================
module            holds
================  =================================================================
``records``       FrameGT, VehicleGT (and their JSON form), the occlusion rule
``projection``    SceneObject, ProjectedObject, project_static; boxes, crops,
                  silhouette supersets, projected polygon areas
``stages``        frame_geometry → occlusion_candidates → amodal_masks, silhouettes
                  → model_points → vertex_visibility → face_visibility → assemble;
                  frame_ground_truth runs them
================  =================================================================
"""
from .projection import ProjectedObject, SceneObject, polygon_area_px, polygons_area_px, project_static
from .records import (NORMAL_MIN_VISIBLE_FRACTION, OCCLUSION_STATES, PART_PLATE_FRONT, PART_PLATE_REAR, FrameGT,
                      VehicleGT, occlusion_state)
from .stages import (FrameGeometry, LabelBuffers, ModelPoints, Silhouette, VehicleInView, amodal_masks, assemble,
                     face_visibility, frame_geometry, frame_ground_truth, model_points, occlusion_candidates,
                     silhouettes, vertex_visibility)

__all__ = [
    "OCCLUSION_STATES", "NORMAL_MIN_VISIBLE_FRACTION", "occlusion_state", "SceneObject", "ProjectedObject",
    "VehicleGT", "FrameGT", "frame_ground_truth", "project_static", "polygon_area_px", "polygons_area_px",
    "PART_PLATE_FRONT", "PART_PLATE_REAR",
    "LabelBuffers", "FrameGeometry", "VehicleInView", "Silhouette", "ModelPoints", "frame_geometry",
    "occlusion_candidates", "amodal_masks", "silhouettes", "model_points", "vertex_visibility", "face_visibility",
    "assemble",
]
