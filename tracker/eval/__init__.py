"""Evaluation: TrackEval's HOTA/CLEAR/Identity on box IoU, eq. 6 vertex error,
splits by occlusion state, re-identification after total occlusion, the
occlusion classifier's confusion matrix, and the bench report."""
from .evaluate import evaluate, evaluate_frames, metrics_table, write_metrics
from .groundtruth import EvalError, GroundTruth, GTFrame, read_ground_truth
from .matching import match_frames, occlusion_confusion, reid_after_total_occlusion, vertex_error
from .scoring import sequence_data, trackeval_metrics

__all__ = [
    "evaluate", "evaluate_frames", "metrics_table", "write_metrics", "EvalError", "GroundTruth", "GTFrame",
    "read_ground_truth", "match_frames", "occlusion_confusion", "reid_after_total_occlusion", "vertex_error",
    "sequence_data", "trackeval_metrics",
]
