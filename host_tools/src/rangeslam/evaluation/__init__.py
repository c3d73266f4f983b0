"""Ground-truth map evaluation: align a SLAM map to its ground truth, score it by Chamfer distance.

    from rangeslam.evaluation import evaluate_maps
    result = evaluate_maps("out/map.yaml", "worlds/hospital_section.yaml")
    result.chamfer_mean_m, result.chamfer_median_m, result.transform
"""

from .chamfer import ChamferStats, DirectionStats
from .coarse import CoarseOptions
from .evaluate import (
    EvalOptions,
    EvalResult,
    GroundTruth,
    HypothesisResult,
    evaluate_maps,
    evaluate_occupancy_maps,
)
from .maps import OccupancyMap, load_map, save_map
from .preprocess import PreprocessOptions
from .refine import RefineOptions
from .transform import Transform2D, transform_error

__all__ = [
    "ChamferStats", "CoarseOptions", "DirectionStats", "EvalOptions", "EvalResult", "GroundTruth",
    "HypothesisResult", "OccupancyMap", "PreprocessOptions", "RefineOptions", "Transform2D",
    "evaluate_maps", "evaluate_occupancy_maps", "load_map", "save_map", "transform_error",
]
