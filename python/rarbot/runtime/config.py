"""Typed configuration of the C++ deployment runtime, converted to rarbot._core.RuntimeConfig."""

from __future__ import annotations

from dataclasses import dataclass, field

from rarbot import constants as C


@dataclass
class AlignSettings:
    gain: float = C.ALIGN_GAIN
    max_step_m: float = C.ALIGN_MAX_STEP_M
    max_step_rad: float = C.ALIGN_MAX_STEP_RAD
    stop_translation_m: float = C.ALIGN_STOP_TRANSLATION_M
    stop_rotation_rad: float = C.ALIGN_STOP_ROTATION_RAD
    rotation_settle_iterations: int = C.ALIGN_ROTATION_SETTLE_ITERATIONS
    max_iterations: int = 30
    time_limit_s: float = 60.0
    retrieve_every_iteration: bool = True  # Algorithm 2; False retrieves once
    # after the network's stop, refine by image registration (rarbot._core.RegistrationConfig,
    # the runtime's defaults: the simulator's wrist camera)
    refine: bool = False


@dataclass
class SafetySettings:
    max_linear_speed: float = 0.5
    max_angular_speed: float = 3.0
    max_linear_accel: float = 10.0
    max_angular_accel: float = 60.0
    watchdog_s: float = 5.0
    workspace_min: tuple[float, float, float] | None = None  # None: unbounded (the scene sets it)
    workspace_max: tuple[float, float, float] | None = None


@dataclass
class IndexSettings:
    """The retrieval index: exact cosine scan, or approximate FAISS (when the build has it)."""

    kind: str = C.INDEX_EXACT  # one of C.INDEX_KINDS
    hnsw_m: int = 32
    hnsw_ef_construction: int = 40
    hnsw_ef_search: int = 64
    ivf_nlist: int = 0  # 0: round(sqrt(rows))
    ivf_nprobe: int = 16

    def __post_init__(self) -> None:
        if self.kind not in C.INDEX_KINDS:
            raise ValueError(
                f"IndexSettings.kind = {self.kind!r} (expected one of {', '.join(C.INDEX_KINDS)})"
            )


@dataclass
class RuntimeSettings:
    align: AlignSettings = field(default_factory=AlignSettings)
    safety: SafetySettings = field(default_factory=SafetySettings)
    index: IndexSettings = field(default_factory=IndexSettings)
    replay: bool = True
    handle_sigint: bool = True
    intra_op_threads: int = 0

    def to_core(self):
        from rarbot import _core

        cfg = _core.RuntimeConfig()
        align = _core.AlignConfig()
        for name, value in vars(self.align).items():
            if name == "refine":
                refine = align.refine
                refine.enabled = value
                align.refine = refine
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
        cfg.align = align
        cfg.safety = safety
        cfg.index = index
        cfg.replay = self.replay
        cfg.handle_sigint = self.handle_sigint
        cfg.intra_op_threads = self.intra_op_threads
        return cfg
