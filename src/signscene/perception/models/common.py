"""What every model backend shares: local weights, offline loading, device, dtype, timing.

Weights come only from local folders, one sub-folder per model in the Hugging Face layout
(``config.json``, ``model.safetensors``, processor files) under a models directory given as
the ``models_dir`` option (``--models-dir`` on the CLI) or the ``SIGNSCENE_MODELS``
environment variable. Loading never reaches the network: :func:`force_offline` switches the
Hugging Face libraries to offline mode and every ``from_pretrained`` gets
``local_files_only=True`` with a folder path, never a hub id.

torch and transformers are imported inside the functions, so importing this module costs
nothing and works without the ``[models]`` extra.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from signscene.errors import BackendError, ConfigError
from signscene.timing import timed

__all__ = [
    "MODELS_ENV",
    "ModelSpec",
    "StageTimer",
    "resolve_model_dir",
    "force_offline",
    "choose_device",
    "choose_dtype",
    "parse_thresholds",
    "load_pretrained",
    "to_device",
    "chunks",
    "check_batch_size",
]

MODELS_ENV = "SIGNSCENE_MODELS"
"""Environment variable naming the models directory when ``models_dir`` is not given."""


@dataclass(frozen=True, slots=True, kw_only=True)
class ModelSpec:
    """A model a backend can load.

    Attributes:
        folder: Default sub-folder name under the models directory.
        hub_id: Where to get it on a machine with internet (Hugging Face hub id).
        description: What it is, for error messages.
    """

    folder: str
    hub_id: str
    description: str


def resolve_model_dir(model: str | os.PathLike[str] | None, models_dir: str | os.PathLike[str] | None, *, spec: ModelSpec) -> Path:
    """The local folder holding one model's weights.

    Args:
        model: A sub-folder name under ``models_dir``, or a path to a model folder (absolute,
            or containing a path separator); None means ``spec.folder``.
        models_dir: The models directory; None means ``$SIGNSCENE_MODELS``.
        spec: The model's default folder and hub id (for the error message).

    Returns:
        The folder, which exists and holds a ``config.json``.

    Raises:
        BackendError: no models directory is configured, or the folder (or its config.json)
            is missing; the message names the model, where it looked, and the ``hf download``
            that fetches it.
    """
    name = str(model) if model is not None else spec.folder
    as_path = Path(name).expanduser()
    if as_path.is_absolute() or os.sep in name or (os.altsep and os.altsep in name):
        folder = as_path
    else:
        root = models_dir if models_dir is not None else os.environ.get(MODELS_ENV)
        if not root:
            raise BackendError(
                f"no models directory for {spec.description} ({name}): pass --models-dir DIR (option models_dir) "
                f"or set {MODELS_ENV}=DIR; on a machine with internet fetch it with: "
                f"hf download {spec.hub_id} --local-dir DIR/{name}"
            )
        folder = Path(root).expanduser() / name
    if not (folder / "config.json").is_file():
        what = "has no config.json" if folder.is_dir() else "does not exist"
        raise BackendError(
            f"{spec.description} not found: looked in {folder} ({what}); weights are only loaded from local folders. "
            f"On a machine with internet run: hf download {spec.hub_id} --local-dir {folder} "
            f"(then copy the folder here), or point option model= at another model folder"
        )
    return folder


def force_offline() -> None:
    """Switch the Hugging Face libraries to offline mode for this process.

    Sets ``HF_HUB_OFFLINE`` and ``TRANSFORMERS_OFFLINE``; huggingface_hub reads the former
    when it is imported, so an already imported hub gets its constant set too.
    """
    os.environ["HF_HUB_OFFLINE"] = "1"
    os.environ["TRANSFORMERS_OFFLINE"] = "1"
    constants = sys.modules.get("huggingface_hub.constants")
    if constants is not None:
        constants.HF_HUB_OFFLINE = True  # type: ignore[attr-defined]


def choose_device(device: str = "auto") -> Any:
    """A ``torch.device``: ``"auto"`` is CUDA when present, else CPU; else as named (``"cuda:1"``)."""
    import torch

    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    try:
        chosen = torch.device(device)
    except (RuntimeError, TypeError) as exc:
        raise ConfigError(f"device must be 'auto', 'cpu', 'cuda' or 'cuda:N', got {device!r}") from exc
    if chosen.type == "cuda" and not torch.cuda.is_available():
        raise ConfigError(f"device {device!r} asked for, but torch sees no CUDA device; use device='auto' or 'cpu'")
    return chosen


def choose_dtype(dtype: str, device: Any) -> Any:
    """A ``torch.dtype``: ``"auto"`` is float16 on CUDA (half precision) and float32 elsewhere."""
    import torch

    table = {"float32": torch.float32, "float16": torch.float16, "bfloat16": torch.bfloat16}
    if dtype == "auto":
        return torch.float16 if device.type == "cuda" else torch.float32
    if dtype not in table:
        raise ConfigError(f"dtype must be 'auto' or one of {', '.join(table)}, got {dtype!r}")
    return table[dtype]


def parse_thresholds(
    thresholds: Mapping[str, float] | str | None, *, labels: tuple[str, ...], default: float
) -> dict[str, float]:
    """Per-class score thresholds, each in [0, 1], for every label.

    Args:
        thresholds: ``{"stairs": 0.4}``, or the same as text ``"stairs=0.4,lift=0.2"``
            (CLI-friendly); labels not named get ``default``.
        labels: The classes the detector knows.
        default: Threshold of the classes not named.

    Example:
        >>> parse_thresholds("lift=0.2", labels=("stairs", "lift"), default=0.3)
        {'stairs': 0.3, 'lift': 0.2}
    """
    given: dict[str, float] = {}
    if isinstance(thresholds, str):
        for item in filter(None, (part.strip() for part in thresholds.split(","))):
            key, sep, value = item.partition("=")
            if not sep:
                raise ConfigError(f"thresholds must look like 'label=0.3,label=0.4', got item {item!r}")
            try:
                given[key.strip()] = float(value)
            except ValueError as exc:
                raise ConfigError(f"threshold of {key.strip()!r} must be a number, got {value!r}") from exc
    elif thresholds is not None:
        given = {str(k): float(v) for k, v in thresholds.items()}
    unknown = sorted(set(given) - set(labels))
    if unknown:
        raise ConfigError(f"thresholds for unknown class(es) {', '.join(unknown)}; classes: {', '.join(labels)}")
    out = {label: float(given.get(label, default)) for label in labels}
    bad = {k: v for k, v in out.items() if not 0.0 <= v <= 1.0}
    if bad:
        raise ConfigError(f"thresholds must be in [0, 1], got {bad}")
    return out


class StageTimer:
    """Wall-clock seconds and call counts per stage (``preprocess``, ``forward``, ...).

    CUDA work is asynchronous, so :meth:`stage` synchronises the device on exit when one is
    given; the times then include the GPU work of the stage.

    Example:
        >>> timer = StageTimer()
        >>> with timer.stage("forward"):
        ...     pass
        >>> sorted(timer.as_dict()["forward"])
        ['calls', 'seconds']
    """

    def __init__(self) -> None:
        self._seconds: dict[str, float] = {}
        self._calls: dict[str, int] = {}

    @contextmanager
    def stage(self, name: str, device: Any = None) -> Iterator[None]:
        """Time the body of a ``with`` block as one call of stage ``name``."""
        self._calls[name] = self._calls.get(name, 0) + 1
        with timed(name, into=self._seconds):
            try:
                yield
            finally:
                if device is not None and getattr(device, "type", "") == "cuda":
                    import torch

                    torch.cuda.synchronize(device)

    def as_dict(self) -> dict[str, dict[str, float]]:
        """``{stage: {"seconds": total, "calls": n}}``, stages in first-use order."""
        return {k: {"seconds": round(v, 6), "calls": self._calls[k]} for k, v in self._seconds.items()}

    def reset(self) -> None:
        """Forget every measurement (e.g. after a warm-up run)."""
        self._seconds.clear()
        self._calls.clear()


def load_pretrained(loader: Any, folder: Path, *, what: str, **kwargs: Any) -> Any:
    """``loader.from_pretrained(folder, local_files_only=True, **kwargs)`` with a clear error.

    Raises:
        BackendError: the folder does not hold a loadable model or processor of this kind.
    """
    force_offline()
    try:
        return loader.from_pretrained(str(folder), local_files_only=True, **kwargs)
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise BackendError(
            f"could not load the {what} from {folder}: {exc}; the folder must be a Hugging Face model folder "
            "(save_pretrained / hf download layout) of the right model type"
        ) from exc


def to_device(inputs: Mapping[str, Any], device: Any, dtype: Any) -> dict[str, Any]:
    """Processor outputs on ``device``; floating tensors (pixel values) cast to ``dtype``."""
    out = {}
    for key, value in inputs.items():
        if hasattr(value, "to") and hasattr(value, "is_floating_point"):
            value = value.to(device=device, dtype=dtype) if value.is_floating_point() else value.to(device)
        out[key] = value
    return out


def chunks(items: list[Any], size: int) -> Iterator[list[Any]]:
    """Consecutive slices of at most ``size`` items."""
    for start in range(0, len(items), size):
        yield items[start : start + size]


def check_batch_size(batch_size: int) -> int:
    """``batch_size`` as a positive int, else a ConfigError."""
    if int(batch_size) < 1:
        raise ConfigError(f"batch_size must be >= 1, got {batch_size}")
    return int(batch_size)
