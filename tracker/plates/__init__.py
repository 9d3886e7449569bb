"""Licence-plate self-similarity: localisation, descriptor, similarity, re-identification, Table I
(Lee 2013 §2.3, §3.3; docs/plates.md)."""
from .localise import PlateCanvas, PlateView, locate_plate, plate_sharpness, plate_view, refine_corners, to_grey, warp_plate
from .reid import ReidDecision, ReidMatcher, ReidParams, Signature, plate_weight
from .selfsim import SelfSimField, SelfSimParams, self_similarity
from .similarity import LayoutModel, PlateMatchParams, ShapeTolerance, align_plate, plate_field, s_ncc, s_shape, s_ssd
from .table import METHODS, SimilarityTable, similarity_table, table_markdown

__all__ = [
    "PlateCanvas", "PlateView", "locate_plate", "plate_sharpness", "plate_view", "refine_corners", "to_grey",
    "warp_plate", "ReidDecision", "ReidMatcher", "ReidParams", "Signature", "plate_weight", "SelfSimField",
    "SelfSimParams", "self_similarity", "LayoutModel", "PlateMatchParams", "ShapeTolerance", "align_plate",
    "plate_field", "s_ncc", "s_shape", "s_ssd", "METHODS", "SimilarityTable", "similarity_table", "table_markdown",
]
