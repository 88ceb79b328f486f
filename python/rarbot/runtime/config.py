"""Typed configuration of the C++ deployment runtime, converted to rarbot._core.RuntimeConfig.

Every default is read from a default-constructed C++ struct (servo_loop.h AlignConfig,
safety.h SafetyLimits, index_config.h IndexConfig, runtime.h RuntimeConfig) through the bindings:
one source, so `rarbot eval` and rarbot-deploy cannot run with different defaults."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from rarbot import _core

if _core is None:  # pragma: no cover - only when the extension was not built
    import rarbot

    raise ImportError(
        f"rarbot.runtime needs rarbot._core (make install): {rarbot._core_import_error}"
    )

_ALIGN = _core.AlignConfig()
_SAFETY = _core.SafetyLimits()
_INDEX = _core.IndexConfig()
_RUNTIME = _core.RuntimeConfig()


def _workspace_default(corner) -> tuple[float, float, float] | None:
    # The C++ default box is unbounded (+/-inf), which None stands for here.
    values = tuple(float(v) for v in corner)
    return None if all(math.isinf(v) for v in values) else values


@dataclass
class StateSettings:
    """Retrieval by the robot's gripper state (StateRetrievalConfig, servo_loop.h)."""

    filter: str = _ALIGN.state.filter  # "off", "holding" or "holding-width"
    width_tolerance_m: float = _ALIGN.state.width_tolerance_m

    def __post_init__(self) -> None:
        try:  # the C++ names are the only list of filters
            _core.StateRetrievalConfig().filter = self.filter
        except ValueError as exc:
            raise ValueError(f"StateSettings.filter = {self.filter!r}: {exc}") from None


@dataclass
class AlignSettings:
    gain: float = _ALIGN.gain
    max_step_m: float = _ALIGN.max_step_m
    max_step_rad: float = _ALIGN.max_step_rad
    stop_translation_m: float = _ALIGN.stop_translation_m
    stop_rotation_rad: float = _ALIGN.stop_rotation_rad
    rotation_settle_iterations: int = _ALIGN.rotation_settle_iterations
    max_iterations: int = _ALIGN.max_iterations
    time_limit_s: float = _ALIGN.time_limit_s
    retrieve_every_iteration: bool = _ALIGN.retrieve_every_iteration  # False retrieves once
    # after the network's stop, refine by image registration (rarbot._core.RegistrationConfig,
    # the runtime's defaults: the simulator's wrist camera)
    refine: bool = _ALIGN.refine.enabled
    # after the stop, move along z by the bottleneck view's object top minus the live view's
    # (rarbot._core.HeightConfig): the replay starts as far above the live object as the
    # demonstration did above its own
    height: bool = _ALIGN.height.enabled
    # retrieval among the demonstrations that started in the robot's gripper state
    state: StateSettings = field(default_factory=StateSettings)


@dataclass
class SafetySettings:
    max_linear_speed: float = _SAFETY.max_linear_speed
    max_angular_speed: float = _SAFETY.max_angular_speed
    max_linear_accel: float = _SAFETY.max_linear_accel
    max_angular_accel: float = _SAFETY.max_angular_accel
    watchdog_s: float = _SAFETY.watchdog_s
    # None: unbounded (the C++ default; the scene or the driver sets the box)
    workspace_min: tuple[float, float, float] | None = _workspace_default(_SAFETY.workspace_min)
    workspace_max: tuple[float, float, float] | None = _workspace_default(_SAFETY.workspace_max)


@dataclass
class IndexSettings:
    """The retrieval index: exact cosine scan, or approximate FAISS (when the build has it)."""

    kind: str = _INDEX.kind  # "exact", "faiss-hnsw" or "faiss-ivf" (IndexConfig.kind)
    hnsw_m: int = _INDEX.hnsw_m
    hnsw_ef_construction: int = _INDEX.hnsw_ef_construction
    hnsw_ef_search: int = _INDEX.hnsw_ef_search
    ivf_nlist: int = _INDEX.ivf_nlist  # 0: round(sqrt(rows))
    ivf_nprobe: int = _INDEX.ivf_nprobe
    # demos without the encoder's features: refused unless True (then left out, with a warning)
    allow_demos_without_features: bool = _INDEX.allow_demos_without_features

    def __post_init__(self) -> None:
        try:  # the C++ names are the only list of kinds
            _core.IndexConfig().kind = self.kind
        except ValueError as exc:
            raise ValueError(f"IndexSettings.kind = {self.kind!r}: {exc}") from None


_DEADLINES = _RUNTIME.deadlines


@dataclass
class DeadlineSettings:
    """The runtime's call guard (seconds); a call past its deadline is a watchdog stop."""

    query_s: float = _DEADLINES.query_s
    observe_s: float = _DEADLINES.observe_s
    motion_s: float = _DEADLINES.motion_s
    twist_margin_s: float = _DEADLINES.twist_margin_s


@dataclass
class RuntimeSettings:
    align: AlignSettings = field(default_factory=AlignSettings)
    safety: SafetySettings = field(default_factory=SafetySettings)
    index: IndexSettings = field(default_factory=IndexSettings)
    deadlines: DeadlineSettings = field(default_factory=DeadlineSettings)
    replay: bool = _RUNTIME.replay
    handle_sigint: bool = _RUNTIME.handle_sigint
    intra_op_threads: int = _RUNTIME.intra_op_threads
    # the first N demonstrations of each object in the memory, in the buffer's order (0: all)
    demos_per_object: int = _RUNTIME.demos_per_object

    def to_core(self):
        cfg = _core.RuntimeConfig()
        align = _core.AlignConfig()
        for name, value in vars(self.align).items():
            if name == "refine":
                refine = align.refine
                refine.enabled = value
                align.refine = refine
            elif name == "height":
                height = align.height
                height.enabled = value
                align.height = height
            elif name == "state":
                state = _core.StateRetrievalConfig()
                state.filter = value.filter  # ValueError naming the valid filters
                state.width_tolerance_m = value.width_tolerance_m
                align.state = state
            else:
                setattr(align, name, value)
        safety = _core.SafetyLimits()
        for name, value in vars(self.safety).items():
            if name.startswith("workspace_"):
                if value is not None:
                    setattr(safety, name, list(value))
            else:
                setattr(safety, name, value)
        index = _core.IndexConfig()
        for name, value in vars(self.index).items():
            setattr(index, name, value)
        deadlines = _core.CallDeadlines()
        for name, value in vars(self.deadlines).items():
            setattr(deadlines, name, value)
        cfg.align = align
        cfg.safety = safety
        cfg.index = index
        cfg.deadlines = deadlines
        cfg.replay = self.replay
        cfg.handle_sigint = self.handle_sigint
        cfg.intra_op_threads = self.intra_op_threads
        cfg.demos_per_object = self.demos_per_object  # ValueError below 0
        return cfg
