"""rarbot.runtime: the C++ deployment runtime (Algorithm 2: retrieve, align, replay) from Python.

The episodes run in C++ with the GIL released; any rarbot._core.Robot works, including a driver
written in Python (its overrides re-acquire the GIL)."""

from __future__ import annotations

import warnings
from pathlib import Path

from rarbot.runtime.config import (
    AlignSettings,
    DeadlineSettings,
    IndexSettings,
    RuntimeSettings,
    SafetySettings,
    StateSettings,
)

__all__ = [
    "AlignSettings",
    "DeadlineSettings",
    "IndexSettings",
    "RuntimeSettings",
    "SafetySettings",
    "StateSettings",
    "load_runtime",
]


def load_runtime(
    buffer: str | Path,
    align_model: str | Path,
    encoder_model: str | Path | None,
    settings: RuntimeSettings | None = None,
):
    """Loads a rarbot._core.Runtime; raises ValueError/RuntimeError naming the file and field.
    A buffer with demos that lack the encoder's features is refused unless
    settings.index.allow_demos_without_features; then a warning names the demos left out.
    encoder_model None: no retrieval and no memory, for a non-goal-conditioned aligner only
    (BC-GUAPO's; its manifest's goal_conditioned false)."""
    from rarbot import _core

    for what, path in (
        ("buffer", buffer),
        ("align_model", align_model),
        ("encoder_model", encoder_model),
    ):
        if path is not None and not Path(path).is_dir():
            raise FileNotFoundError(f"load_runtime: {what} {path} is not a directory")
    runtime = _core.Runtime.load(
        Path(buffer),
        Path(align_model),
        None if encoder_model is None else Path(encoder_model),
        (settings or RuntimeSettings()).to_core(),
    )
    warn_demos_without_features(runtime, buffer)
    return runtime


def warn_demos_without_features(runtime, buffer: str | Path) -> None:
    """A warning naming the demos the runtime left out of retrieval for lack of features."""
    missing = list(runtime.demos_without_features)
    if missing:
        warnings.warn(
            f"{buffer}: {len(missing)} demos have no features of this encoder and are left out "
            f"of retrieval: {', '.join(missing)}",
            stacklevel=3,
        )
