"""``features``: the feature-point vehicle tracker of Roberts 2008 (docs/features.md).

harris (feature selection, eq. 1–2), change (three-frame change detection), ssd (SSD
tracking, eq. 3), grouping (points into vehicles), params (:class:`FeaturesParams`) and
method (the :class:`Features` method, registered as ``features``).
"""
from .change import ChangeMask, ChangeRegions, three_frame_change
from .grouping import FeaturePoints, coherent_motion, ownership
from .harris import harris_quality, select_features
from .method import Features, FeaturesParams
from .ssd import ssd_search

__all__ = ["Features", "FeaturesParams", "ChangeMask", "ChangeRegions", "three_frame_change", "FeaturePoints",
           "coherent_motion", "ownership", "harris_quality", "select_features", "ssd_search"]
