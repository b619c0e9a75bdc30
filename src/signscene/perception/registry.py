"""The backend registry: (role, name) -> a lazily imported class.

Nothing is imported when this module loads: each entry names its class as a
``"module:Class"`` string and the Python packages it needs, so :func:`list_backends` can
say what is usable (and why not) without importing any vendor library, and
:func:`create` imports only the one backend asked for.

Example:
    >>> from signscene.perception import create
    >>> estimator = create("depth", "densify", min_confidence=2)
    >>> type(estimator).__name__
    'JointBilateralDepthEstimator'

Adding a backend is one :class:`BackendSpec` in ``_BUILTIN`` (or a :func:`register` call
from a plugin or a test). A model backend lists its packages in ``requires`` and its extra
in ``extra``; it then shows as unavailable, with the ``pip install`` that fixes it, until
they are installed.
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
from dataclasses import dataclass
from typing import Any, Literal, overload

from signscene.errors import BackendError, ConfigError
from signscene.perception.base import (
    DepthEstimator,
    MaskRefiner,
    PathSegmenter,
    Role,
    SignDetector,
    StructureDetector,
)

__all__ = ["BackendSpec", "BackendInfo", "register", "unregister", "create", "list_backends", "backend_names"]

_PROTOCOLS: dict[Role, type] = {
    Role.SIGNS: SignDetector,
    Role.STRUCTURES: StructureDetector,
    Role.PATHS: PathSegmenter,
    Role.DEPTH: DepthEstimator,
    Role.MASKS: MaskRefiner,
}


@dataclass(frozen=True, slots=True, kw_only=True)
class BackendSpec:
    """One registry entry.

    Attributes:
        role: What the backend does.
        name: Its name within the role (``"ocr"``, ``"geometric"``, ...).
        target: ``"package.module:ClassName"``, imported on first use.
        description: One line for ``list_backends`` and the CLI.
        requires: Top-level Python packages the backend imports (checked without importing).
        extra: The ``signscene[...]`` extra that installs ``requires``; None for core packages.
    """

    role: Role
    name: str
    target: str
    description: str
    requires: tuple[str, ...] = ()
    extra: str | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class BackendInfo:
    """What :func:`list_backends` reports about one entry.

    Attributes:
        role: What the backend does.
        name: Its name within the role.
        extra: The extra that installs its dependencies, or None (core).
        available: Whether its required packages can be imported here.
        reason: Why it is unavailable and how to fix it; empty when available.
        description: One line.
    """

    role: Role
    name: str
    extra: str | None
    available: bool
    reason: str
    description: str


_P = "signscene.perception"
_BUILTIN: tuple[BackendSpec, ...] = (
    BackendSpec(
        role=Role.SIGNS,
        name="ocr",
        target=f"{_P}.signs_ocr:OcrSignDetector",
        description="sign boards from rapidocr text detection grouped with board colour evidence (offline)",
        requires=("rapidocr", "onnxruntime"),
    ),
    BackendSpec(
        role=Role.SIGNS,
        name="annotations",
        target=f"{_P}.annotations:AnnotationSignDetector",
        description="simulator ground truth sign masks and text from a scenario's annotations/",
    ),
    BackendSpec(
        role=Role.STRUCTURES,
        name="geometric",
        target=f"{_P}.structures_geometric:GeometricStructureDetector",
        description=("escalators and stairs (up or down) as inclines in a gravity-aligned height map of depth, "
                     "travelators as low decks between balustrades, lifts as centre-opening doors on a wall (offline)"),
    ),
    BackendSpec(
        role=Role.STRUCTURES,
        name="annotations",
        target=f"{_P}.annotations:AnnotationStructureDetector",
        description="simulator ground truth structure masks and classes from a scenario's annotations/",
    ),
    BackendSpec(
        role=Role.PATHS,
        name="geometric",
        target=f"{_P}.paths:GeometricPathSegmenter",
        description="pixels on the gravity-aligned ground plane found by RANSAC in depth",
    ),
    BackendSpec(
        role=Role.PATHS,
        name="seeded",
        target=f"{_P}.paths:SeededPathSegmenter",
        description="region growing in Lab colour and depth normals from seeds at the image bottom",
    ),
    BackendSpec(
        role=Role.PATHS,
        name="annotations",
        target=f"{_P}.annotations:AnnotationPathSegmenter",
        description="simulator ground truth path masks from a scenario's annotations/",
    ),
    BackendSpec(
        role=Role.DEPTH,
        name="sensor",
        target=f"{_P}.depth:SensorDepthEstimator",
        description="the frame's sensor depth, nearest-upsampled to the RGB resolution",
    ),
    BackendSpec(
        role=Role.DEPTH,
        name="densify",
        target=f"{_P}.depth:JointBilateralDepthEstimator",
        description="sparse or low-resolution sensor depth upsampled edge-aware, guided by the RGB image",
    ),
    BackendSpec(
        role=Role.SIGNS,
        name="grounding-dino",
        target=f"{_P}.models.detect:GroundingDinoSignDetector",
        description="GroundingDINO prompted with 'sign' (local weights: --models-dir)",
        requires=("torch", "transformers"),
        extra="models",
    ),
    BackendSpec(
        role=Role.SIGNS,
        name="owlv2",
        target=f"{_P}.models.detect:Owlv2SignDetector",
        description="OWLv2 prompted with 'sign' (local weights: --models-dir)",
        requires=("torch", "transformers"),
        extra="models",
    ),
    BackendSpec(
        role=Role.STRUCTURES,
        name="grounding-dino",
        target=f"{_P}.models.detect:GroundingDinoStructureDetector",
        description="GroundingDINO prompted with escalator, stairs, lift, travelator (local weights)",
        requires=("torch", "transformers"),
        extra="models",
    ),
    BackendSpec(
        role=Role.STRUCTURES,
        name="owlv2",
        target=f"{_P}.models.detect:Owlv2StructureDetector",
        description="OWLv2 prompted with escalator, stairs, lift, travelator (local weights)",
        requires=("torch", "transformers"),
        extra="models",
    ),
    BackendSpec(
        role=Role.MASKS,
        name="sam2",
        target=f"{_P}.models.sam2:Sam2MaskRefiner",
        description="SAM2 masks prompted with the detectors' boxes (local weights)",
        requires=("torch", "transformers"),
        extra="models",
    ),
    BackendSpec(
        role=Role.PATHS,
        name="sam2-path",
        target=f"{_P}.models.sam2:Sam2PathSegmenter",
        description="SAM2 prompted with points along the image bottom, GeNIE recipe (local weights)",
        requires=("torch", "transformers"),
        extra="models",
    ),
    BackendSpec(
        role=Role.DEPTH,
        name="depth-anything",
        target=f"{_P}.models.depth:DepthAnythingDepthEstimator",
        description="Depth Anything metric depth, aligned to sensor depth when present (local weights)",
        requires=("torch", "transformers"),
        extra="models",
    ),
)

_REGISTRY: dict[tuple[Role, str], BackendSpec] = {(s.role, s.name): s for s in _BUILTIN}


def _role(role: Role | str) -> Role:
    try:
        return Role(role)
    except ValueError as exc:
        raise BackendError(f"unknown perception role {role!r}; roles: {', '.join(r.value for r in Role)}") from exc


def _install_hint(spec: BackendSpec) -> str:
    if spec.extra:
        return f"pip install 'signscene[{spec.extra}]'"
    return "pip install signscene (they are core dependencies; the environment is incomplete)"


def _missing_packages(spec: BackendSpec) -> list[str]:
    missing = []
    for package in spec.requires:
        try:
            found = importlib.util.find_spec(package) is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            missing.append(package)
    return missing


def _unavailable_reason(spec: BackendSpec) -> str:
    missing = _missing_packages(spec)
    if not missing:
        return ""
    return f"missing Python package(s) {', '.join(missing)}; install them with: {_install_hint(spec)}"


def register(spec: BackendSpec, *, replace: bool = False) -> None:
    """Add a backend (a plugin's, or a test's canned one).

    Raises:
        BackendError: ``(role, name)`` is taken and ``replace`` is False, or ``target`` is
            not a ``"module:Class"`` string.
    """
    role = _role(spec.role)
    if spec.target.count(":") != 1 or not all(spec.target.split(":")):
        raise BackendError(f"backend target must be 'package.module:ClassName', got {spec.target!r}")
    key = (role, spec.name)
    if key in _REGISTRY and not replace:
        raise BackendError(f"a {role.value} backend named {spec.name!r} is already registered; pass replace=True")
    _REGISTRY[key] = spec


def unregister(role: Role | str, name: str) -> None:
    """Remove a backend; unknown names raise :class:`BackendError` like :func:`create`."""
    _REGISTRY.pop((_role(role), _spec(role, name).name))


def backend_names(role: Role | str) -> list[str]:
    """Registered names of one role, sorted."""
    role = _role(role)
    return sorted(name for r, name in _REGISTRY if r is role)


def _spec(role: Role | str, name: str) -> BackendSpec:
    role = _role(role)
    spec = _REGISTRY.get((role, name))
    if spec is None:
        known = ", ".join(backend_names(role)) or "(none)"
        raise BackendError(f"unknown {role.value} backend {name!r}; known {role.value} backends: {known}")
    return spec


def list_backends(role: Role | str | None = None) -> list[BackendInfo]:
    """Every registered backend (of one role, if given), sorted by role then name."""
    roles = list(Role) if role is None else [_role(role)]
    out = []
    for r in roles:
        for name in backend_names(r):
            spec = _REGISTRY[(r, name)]
            reason = _unavailable_reason(spec)
            out.append(
                BackendInfo(
                    role=r, name=name, extra=spec.extra, available=not reason, reason=reason, description=spec.description
                )
            )
    return out


def _load_class(spec: BackendSpec) -> type:
    module_name, class_name = spec.target.split(":")
    reason = _unavailable_reason(spec)
    if reason:
        raise BackendError(f"{spec.role.value} backend {spec.name!r} is unavailable: {reason}")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise BackendError(
            f"{spec.role.value} backend {spec.name!r} failed to import {module_name} ({exc}); "
            f"install its dependencies with: {_install_hint(spec)}"
        ) from exc
    try:
        return getattr(module, class_name)
    except AttributeError as exc:
        raise BackendError(f"{spec.role.value} backend {spec.name!r}: {module_name} has no {class_name}") from exc


def _check_options(cls: type, spec: BackendSpec, options: dict[str, Any]) -> None:
    parameters = inspect.signature(cls).parameters.values()
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters):
        return
    accepted = [p.name for p in parameters if p.kind in (inspect.Parameter.KEYWORD_ONLY, inspect.Parameter.POSITIONAL_OR_KEYWORD)]
    unknown = sorted(set(options) - set(accepted))
    if unknown:
        raise ConfigError(
            f"unknown option(s) {', '.join(map(repr, unknown))} for {spec.role.value} backend {spec.name!r}; "
            f"its options: {', '.join(accepted) or '(none)'}"
        )


@overload
def create(role: Literal[Role.SIGNS, "signs"], name: str, **options: Any) -> SignDetector: ...
@overload
def create(role: Literal[Role.STRUCTURES, "structures"], name: str, **options: Any) -> StructureDetector: ...
@overload
def create(role: Literal[Role.PATHS, "paths"], name: str, **options: Any) -> PathSegmenter: ...
@overload
def create(role: Literal[Role.DEPTH, "depth"], name: str, **options: Any) -> DepthEstimator: ...
@overload
def create(role: Literal[Role.MASKS, "masks"], name: str, **options: Any) -> MaskRefiner: ...
@overload
def create(role: Role | str, name: str, **options: Any) -> Any: ...
def create(role: Role | str, name: str, **options: Any) -> Any:
    """Build the backend ``name`` of ``role`` with keyword ``options``.

    Raises:
        BackendError: the name is unknown (the message lists the known ones), its packages
            are missing (the message names the ``pip install``), or it fails to load.
        ConfigError: an option is not one the backend takes (the message lists them).
    """
    spec = _spec(role, name)
    cls = _load_class(spec)
    _check_options(cls, spec, options)
    backend = cls(**options)
    protocol = _PROTOCOLS[spec.role]
    if not isinstance(backend, protocol):
        raise BackendError(
            f"{spec.role.value} backend {spec.name!r} ({spec.target}) does not implement {protocol.__name__}"
        )
    return backend
