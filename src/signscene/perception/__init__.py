"""Perception: one-method backend protocols and a registry that builds them by name.

Roles and their protocols (:mod:`signscene.perception.base`): ``signs``
(:class:`SignDetector`), ``structures`` (:class:`StructureDetector`), ``paths``
(:class:`PathSegmenter`), ``depth`` (:class:`DepthEstimator`). Backends are created with
:func:`create` (``create("paths", "seeded", use_depth=False)``) and listed with
:func:`list_backends`; importing this package imports no backend.
"""

from signscene.perception.base import (
    SIGN_LABEL,
    STRUCTURE_LABELS,
    DepthEstimate,
    DepthEstimator,
    PathSegmenter,
    Role,
    SignDetector,
    StructureDetector,
)
from signscene.perception.registry import (
    BackendInfo,
    BackendSpec,
    backend_names,
    create,
    list_backends,
    register,
    unregister,
)

__all__ = [
    "SIGN_LABEL",
    "STRUCTURE_LABELS",
    "BackendInfo",
    "BackendSpec",
    "DepthEstimate",
    "DepthEstimator",
    "PathSegmenter",
    "Role",
    "SignDetector",
    "StructureDetector",
    "backend_names",
    "create",
    "list_backends",
    "register",
    "unregister",
]
