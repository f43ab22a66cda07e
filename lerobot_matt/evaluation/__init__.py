"""The evaluator behind ``lerobot-matt evaluate``: every method on the same episodes, the paper's Table
metrics in the reference and the paper aggregation, behaviour metrics, and the paper's two figures.

Heavy pieces (torch, lerobot, matplotlib) are imported only where they are used.
"""

from lerobot_matt.evaluation.config import (
    EvaluateConfig,
    EvaluationInputError,
    MethodSpec,
    parse_methods,
    parse_seeds,
)
from lerobot_matt.evaluation.method_protocol import Method
from lerobot_matt.evaluation.methods import MethodKind, method_kinds, register_method_kind

__all__ = [
    "EvaluateConfig",
    "EvaluationInputError",
    "Method",
    "MethodKind",
    "MethodSpec",
    "method_kinds",
    "parse_methods",
    "parse_seeds",
    "register_method_kind",
]
