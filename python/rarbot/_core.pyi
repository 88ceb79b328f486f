"""Type stubs for rarbot._core, the C++ extension. One section per component; append yours."""

from __future__ import annotations

import os
import pathlib
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING, overload

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from rarbot.buffer import Demonstration

__version__: str

# ---------------------------------------------------------------------------------------------
# geometry (bindings/geometry.cc). SE(3) poses are (4, 4) float64 arrays, Pose4 arrays are
# (4,) = (x, y, z, theta), twists (6,) = (vx, vy, vz, wx, wy, wz). Bad shapes/dtypes raise
# ValueError naming the function, the argument and the expected shape.
# ---------------------------------------------------------------------------------------------

class Pose4:
    """4-DoF pose (x, y, z, theta) in the world frame, or a displacement in a yaw frame."""

    x: float
    y: float
    z: float
    theta: float
    def __init__(
        self, x: float = 0.0, y: float = 0.0, z: float = 0.0, theta: float = 0.0
    ) -> None: ...
    def to_numpy(self) -> npt.NDArray[np.float64]: ...
    @staticmethod
    def from_numpy(a: npt.ArrayLike) -> Pose4: ...
    def translation(self) -> npt.NDArray[np.float64]: ...
    def is_finite(self) -> bool: ...
    def __array__(
        self, dtype: npt.DTypeLike | None = None, copy: bool | None = None
    ) -> npt.NDArray[np.float64]: ...
    def __eq__(self, other: object) -> bool: ...
    def __ne__(self, other: object) -> bool: ...

class Twist:
    """End-effector-frame twist: v (m/s, (3,)) then w (rad/s, (3,))."""

    v: npt.NDArray[np.float64]
    w: npt.NDArray[np.float64]
    def __init__(self, v: npt.ArrayLike | None = None, w: npt.ArrayLike | None = None) -> None: ...
    def to_numpy(self) -> npt.NDArray[np.float64]: ...
    @staticmethod
    def from_numpy(a: npt.ArrayLike) -> Twist: ...
    def __eq__(self, other: object) -> bool: ...

@overload
def wrap_angle(angle: float) -> float: ...
@overload
def wrap_angle(angle: npt.ArrayLike) -> npt.NDArray[np.float64]: ...
def gripper_down() -> npt.NDArray[np.float64]: ...
def yaw_frame_to_se3(pose: Pose4) -> npt.NDArray[np.float64]: ...
def end_effector_to_se3(pose: Pose4) -> npt.NDArray[np.float64]: ...
def yaw_frame_from_se3(T: npt.ArrayLike) -> Pose4: ...
def end_effector_from_se3(T: npt.ArrayLike) -> Pose4: ...
def displacement_in_end_effector(p: Pose4, b: Pose4) -> Pose4: ...
def apply_displacement(p: Pose4, d: Pose4) -> Pose4: ...
def displacements_in_end_effector(
    p: npt.ArrayLike, b: npt.ArrayLike
) -> npt.NDArray[np.float64]: ...
def apply_displacements(p: npt.ArrayLike, d: npt.ArrayLike) -> npt.NDArray[np.float64]: ...
def exp_se3(xi: npt.ArrayLike) -> npt.NDArray[np.float64]: ...
def log_se3(T: npt.ArrayLike) -> npt.NDArray[np.float64]: ...
def integrate_twist(T_WE: npt.ArrayLike, twist: Twist, dt: float) -> npt.NDArray[np.float64]: ...
def twist_between(from_T: npt.ArrayLike, to_T: npt.ArrayLike, dt: float) -> Twist: ...

class PoseSampler:
    """Algorithm 1's pose distribution around a bottleneck (metres, radians)."""

    near_fraction: float
    near_sigma_xy: float
    near_sigma_z: float
    near_sigma_theta: float
    far_yaw_range: float
    max_yaw_turn: float
    min_height_above_bottleneck: float
    max_height: float
    table_margin: float
    far_view_fraction: float
    def __init__(self) -> None: ...

class SamplingRegion:
    """Where collection poses may go: the end-effector box and the camera geometry."""

    x_min: float
    x_max: float
    y_min: float
    y_max: float
    z_max: float
    camera_in_yaw_frame: npt.NDArray[np.float64]
    tan_half_fovy: float
    view_surface_z: float
    def __init__(self) -> None: ...

def sample_collection_poses(
    region: SamplingRegion, bottleneck: Pose4, count: int, seed: int = 0, sampler: PoseSampler = ...
) -> list[Pose4]: ...
def limit_to_robot(sampler: PoseSampler, info: RobotInfo) -> PoseSampler: ...

# ---------------------------------------------------------------------------------------------
# robot (bindings/robot.cc). Robot is bound with pybind11's smart_holder: a C++ owner keeps a
# Python driver alive. C++ subclasses bound elsewhere must use py::smart_holder too.
# ---------------------------------------------------------------------------------------------

class CameraIntrinsics:
    height: int
    width: int
    fovy_deg: float
    def __init__(self, height: int = 128, width: int = 128, fovy_deg: float = 42.0) -> None: ...
    def __eq__(self, other: object) -> bool: ...

class RgbdImage:
    """Wrist RGB-D observation; rgb and depth return copies."""

    @property
    def height(self) -> int: ...
    @property
    def width(self) -> int: ...
    @property
    def rgb(self) -> npt.NDArray[np.uint8]: ...
    @property
    def depth(self) -> npt.NDArray[np.float32]: ...
    @overload
    def __init__(self) -> None: ...
    @overload
    def __init__(self, rgb: npt.NDArray[np.uint8], depth: npt.NDArray[np.floating]) -> None: ...
    def empty(self) -> bool: ...

class GripperState:
    known: bool
    holding: bool
    width_m: float  # NaN when not measured
    def __init__(
        self, known: bool = False, holding: bool = False, width_m: float = ...
    ) -> None: ...

class MoveResult:
    ok: bool
    reason: str
    timed_out: bool
    executed_pose: Pose4 | None
    executed_twist: Twist | None
    def __init__(self, ok: bool = True, reason: str = "") -> None: ...
    @staticmethod
    def success() -> MoveResult: ...
    @staticmethod
    def failure(reason: str) -> MoveResult: ...
    @staticmethod
    def timeout(reason: str) -> MoveResult:
        """A call that did not return within its deadline (ends the episode watchdog)."""
    def __bool__(self) -> bool: ...
    def __eq__(self, other: object) -> bool: ...

def validate_pose4(pose: Pose4, what: str) -> MoveResult: ...
def check_observation(image: RgbdImage, source: str) -> None: ...

class CameraModel:
    """Pinhole model at the delivered image size (pixels); optical centre in the yaw frame (m)."""

    height: int
    width: int
    fx: float
    fy: float
    cx: float
    cy: float
    offset_x_m: float
    offset_y_m: float
    @overload
    def __init__(self) -> None: ...
    @overload
    def __init__(
        self,
        height: int,
        width: int,
        fx: float,
        fy: float,
        cx: float,
        cy: float,
        offset_x_m: float = 0.0,
        offset_y_m: float = 0.0,
    ) -> None: ...
    @staticmethod
    def from_fovy(
        height: int, width: int, fovy_deg: float, offset_x_m: float = 0.0, offset_y_m: float = 0.0
    ) -> CameraModel: ...
    @property
    def fovy_deg(self) -> float: ...

class RobotInfo:
    """A driver's self-description."""

    driver: str
    image_height: int
    image_width: int
    camera: CameraModel | None
    depth_unit_m: float
    workspace_min: tuple[float, float, float] | None
    workspace_max: tuple[float, float, float] | None
    max_linear_speed: float
    max_angular_speed: float
    max_linear_accel: float
    max_yaw_turn: float  # rad, either way from a taught pose; 0: not stated (any yaw)
    capabilities: list[str]
    def __init__(self) -> None: ...
    def has(self, capability: str) -> bool: ...

class TaskOutcome:
    success: bool
    progress: float
    detail: str
    object: str
    split: str
    task: str
    def __init__(
        self,
        success: bool = False,
        progress: float = 0.0,
        detail: str = "",
        object: str = "",
        split: str = "",
        task: str = "",
    ) -> None: ...

class TeachSample:
    """One reading of an arm in teach mode: pose (4x4 T_WE, world), gripper, time, button."""

    def __init__(
        self,
        pose: npt.ArrayLike,
        gripper: float = 0.0,
        robot_time_s: float = 0.0,
        button: bool = False,
    ) -> None: ...
    @property
    def pose(self) -> npt.NDArray[np.float64]: ...
    @property
    def gripper(self) -> float: ...
    @property
    def robot_time_s(self) -> float: ...
    @property
    def button(self) -> bool: ...

class Robot:
    """Abstract driver; subclass in Python (call super().__init__()) and implement every method
    but move_by, which defaults to move_to(apply_displacement(ee_pose(), d)). connect,
    disconnect and info are optional; a simulator adds reset_episode and judge_episode; an arm
    a person can guide adds set_teach_mode and read_teach."""

    def __init__(self) -> None: ...
    def observe(self) -> RgbdImage: ...
    def ee_pose(self) -> Pose4: ...
    def move_to(self, target_world: Pose4) -> MoveResult: ...
    def move_by(self, displacement_ee: Pose4) -> MoveResult: ...
    def apply_twist(self, twist_ee: Twist, dt: float) -> MoveResult: ...
    def set_gripper(self, command: float) -> None: ...
    def stop(self) -> None: ...
    def gripper_state(self) -> GripperState: ...
    def now(self) -> float:
        """The robot's clock (s) for the watchdog and time limits; override in a simulator."""
        ...
    def connect(self) -> None: ...
    def disconnect(self) -> None: ...
    def info(self) -> RobotInfo: ...
    def __enter__(self) -> Robot: ...
    def __exit__(self, *args: object) -> None: ...
    def has_episode_control(self) -> bool: ...
    def reset_episode(self, seed: int) -> None: ...
    def judge_episode(self, settle: bool = True, settle_s: float = 2.5) -> TaskOutcome: ...
    def has_teach_control(self) -> bool: ...
    def set_teach_mode(self, on: bool) -> None: ...
    def read_teach(self) -> TeachSample: ...

class GrpcRobotOptions:
    connect_timeout_s: float
    query_deadline_s: float
    observe_deadline_s: float
    motion_deadline_s: float
    twist_margin_s: float
    episode_deadline_s: float
    heartbeat_ms: int
    max_message_bytes: int
    def __init__(self) -> None: ...

class GrpcRobot(Robot):
    """A robot served by `rarbot robot serve` (rarbot.robot.v1 over gRPC)."""

    def __init__(self, address: str, options: GrpcRobotOptions = ...) -> None: ...
    @property
    def address(self) -> str: ...
    @property
    def connection_error(self) -> str: ...
    @property
    def heartbeats(self) -> int: ...
    def stream_twists(self, twists: list[Twist], dt: float) -> tuple[MoveResult, int]: ...

def grpc_address_from_url(url: str) -> str: ...
def load_robot_plugin(
    library: str | os.PathLike[str], config_path: str | os.PathLike[str] = ...
) -> Robot: ...
def _drive_robot_for_test(robot: Robot, n: int, in_thread: bool = True) -> dict[str, object]: ...

class _RobotHolderForTest:
    def __init__(self, robot: Robot) -> None: ...
    def drive(self, n: int) -> dict[str, object]: ...

# ---------------------------------------------------------------------------------------------
# buffer (bindings/buffer.cc). The C++ rarbot::MemoryBuffer over the same files as
# rarbot.buffer.MemoryBuffer (h5py). Demonstrations cross as rarbot.buffer.Demonstration.
# rarbot::BufferError is raised as the matching rarbot.buffer.errors class (ShapeError and
# InvalidValueError are ValueErrors, BufferIOError an OSError; all carry path/field/expected/got).
# ---------------------------------------------------------------------------------------------

class MemoryBuffer:
    @staticmethod
    def create(path: str | os.PathLike[str]) -> MemoryBuffer: ...
    @staticmethod
    def open(
        path: str | os.PathLike[str], skip_invalid: bool = False, verify_checksums: bool = False
    ) -> MemoryBuffer: ...
    def append(self, demo: Demonstration, gzip_level: int = 0, checksum: bool = True) -> str: ...
    def replace(
        self, name: str, demo: Demonstration, gzip_level: int = 0, checksum: bool = True
    ) -> str: ...
    def names(self) -> list[str]: ...
    @property
    def entries(self) -> list[dict[str, object]]: ...
    @property
    def invalid(self) -> list[tuple[str, str]]: ...
    @property
    def ignored(self) -> list[str]: ...
    @property
    def path(self) -> pathlib.Path: ...
    def __len__(self) -> int: ...
    def load(self, name: str, observations: bool = True) -> Demonstration: ...
    def write_features(
        self,
        encoder: str,
        weights_hash: str,
        feats: dict[str, tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]],
    ) -> None: ...
    def read_features(
        self, encoder: str, weights_hash: str
    ) -> dict[str, tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]]: ...
    def read_feature_matrix(self, encoder: str, weights_hash: str) -> dict[str, object]:
        """demo_names, obs f32[R, D], row_demo i32[R], row_obs i32[R], bottleneck f32[N, D]."""
    def feature_keys(self) -> list[str]: ...
    def write_frame_features(
        self,
        encoder: str,
        weights_hash: str,
        feats: dict[str, npt.NDArray[np.float32]],
        approach: dict[str, npt.NDArray[np.float32]] | None = None,
    ) -> None: ...
    def read_frame_features(
        self, encoder: str, weights_hash: str, segment: str = "trajectory"
    ) -> dict[str, npt.NDArray[np.float32]]: ...
    def frame_feature_keys(self) -> list[str]: ...

# ---------------------------------------------------------------------------------------------
# models (bindings/models.cc): the LibTorch loaders of the runtime. ModelError is a ValueError
# that names the manifest file and field, or the input and its expected value.
# ---------------------------------------------------------------------------------------------

class ModelError(ValueError): ...

class AlignmentModel:
    @staticmethod
    def load(
        dir: str | os.PathLike[str],
        threads: int = 0,
        verify_sha256: bool = True,
        use_backend: bool = True,
    ) -> AlignmentModel: ...
    def predict(self, live: RgbdImage, goal: RgbdImage) -> Pose4: ...
    def predict_batch(self, live: list[RgbdImage], goal: list[RgbdImage]) -> list[Pose4]: ...
    @property
    def backend(self) -> str: ...
    @property
    def manifest(self) -> dict[str, object]: ...

class EncoderModel:
    @staticmethod
    def load(
        dir: str | os.PathLike[str],
        threads: int = 0,
        verify_sha256: bool = True,
        use_backend: bool = True,
    ) -> EncoderModel: ...
    def encode(self, image: RgbdImage) -> npt.NDArray[np.float32]: ...
    @property
    def dim(self) -> int: ...
    @property
    def encoder_name(self) -> str: ...
    @property
    def weights_hash(self) -> str: ...
    @property
    def backend(self) -> str: ...
    @property
    def manifest(self) -> dict[str, object]: ...

# ---------------------------------------------------------------------------------------------
# runtime (bindings/runtime.cc): Algorithm 2 in C++; episodes run with the GIL released.
# ---------------------------------------------------------------------------------------------

class RegistrationConfig:
    """Fine alignment by image registration (cpp/include/rarbot/runtime/registration.h)."""

    enabled: bool
    fovy_deg: float
    camera_x_m: float
    camera_y_m: float
    max_iterations: int
    gain: float
    stop_translation_m: float
    stop_rotation_rad: float
    min_correlation: float
    max_translation_m: float
    max_rotation_rad: float
    pyramid_levels: int
    ecc_iterations: int
    ecc_epsilon: float
    gaussian_filter_size: int
    grey_weight: float
    def __init__(self) -> None: ...

class Registration:
    @property
    def ok(self) -> bool: ...
    @property
    def displacement(self) -> Pose4: ...
    @property
    def correlation(self) -> float: ...
    @property
    def reason(self) -> str: ...

def register_to_goal(
    live: RgbdImage,
    goal: RgbdImage,
    config: RegistrationConfig = ...,
    rotate: bool = True,
) -> Registration: ...

class AlignConfig:
    gain: float
    max_step_m: float
    max_step_rad: float
    stop_translation_m: float
    stop_rotation_rad: float
    rotation_settle_iterations: int
    max_iterations: int
    time_limit_s: float
    retrieve_every_iteration: bool
    refine: RegistrationConfig
    state: StateRetrievalConfig
    height: HeightConfig
    def __init__(self) -> None: ...

class ObjectTopConfig:
    """How find_object_top tells the object from the table (runtime/object_height.h)."""

    min_above_table_m: float
    percentile: float
    min_pixels: int
    def __init__(self) -> None: ...

class ObjectTop:
    table_depth_m: float
    top_depth_m: float
    pixels: int

def find_object_top(image: RgbdImage, config: ObjectTopConfig = ...) -> ObjectTop | None: ...

class HeightConfig:
    """Alignment's height step after the stop (servo_loop.h HeightConfig)."""

    enabled: bool
    min_shift_m: float
    max_shift_m: float
    floor_margin_m: float
    top: ObjectTopConfig
    def __init__(self) -> None: ...

class StateRetrievalConfig:
    filter: str  # "off" | "holding" | "holding-width"
    width_tolerance_m: float
    def __init__(self) -> None: ...

class SafetyLimits:
    workspace_min: npt.NDArray[np.float64]
    workspace_max: npt.NDArray[np.float64]
    max_linear_speed: float
    max_angular_speed: float
    max_linear_accel: float
    max_angular_accel: float
    watchdog_s: float
    def __init__(self) -> None: ...

class IndexConfig:
    kind: str  # "exact" | "faiss-hnsw" | "faiss-ivf"
    hnsw_m: int
    hnsw_ef_construction: int
    hnsw_ef_search: int
    ivf_nlist: int
    ivf_nprobe: int
    allow_demos_without_features: bool
    def __init__(self) -> None: ...

def faiss_available() -> bool: ...

class CallDeadlines:
    query_s: float
    observe_s: float
    motion_s: float
    twist_margin_s: float
    def __init__(self) -> None: ...

class RuntimeConfig:
    align: AlignConfig
    safety: SafetyLimits
    index: IndexConfig
    replay: bool
    deadlines: CallDeadlines
    handle_sigint: bool
    intra_op_threads: int
    demos_per_object: int  # the first N demos of each object (0: all); ValueError below 0
    def __init__(self) -> None: ...

class PolicyRunConfig:
    max_steps: int
    handle_sigint: bool
    guard_calls: bool
    def __init__(self) -> None: ...

class Policy:  # the baselines' closed-loop policies (policy.h), from the loaders below
    name: str
    method: str  # "bc", "vinn", "bc-guapo"
    dt: float
    image_height: int
    image_width: int
    def act(self, observation: RgbdImage) -> dict: ...  # twist, gripper, demo, step, similarity
    def reset(self) -> None: ...

def load_torch_policy(model_dir: os.PathLike[str] | str, intra_op_threads: int = 0) -> Policy: ...
def load_vinn_policy(
    buffer: os.PathLike[str] | str,
    encoder_model: os.PathLike[str] | str,
    k: int = 5,
    temperature: float = 1.0,
    index: IndexConfig = ...,
    intra_op_threads: int = 0,
    demos_per_object: int = 1,
) -> Policy: ...

class PolicyRunner:
    policy: Policy
    config: PolicyRunConfig
    def __init__(
        self, policy: Policy, config: PolicyRunConfig = ..., limits: SafetyLimits = ...
    ) -> None: ...
    def run_episode(self, robot: Robot, episode: int = 0) -> dict: ...
    def run_judged_episode(
        self, robot: Robot, episode: int = 0, seed: int = 0, settle_s: float | None = None
    ) -> dict: ...
    def set_safety_limits(self, limits: SafetyLimits) -> None: ...

class ExactCosineIndex:
    size: int
    dim: int
    def __init__(self, features: npt.ArrayLike, row_demo: npt.ArrayLike) -> None: ...
    def search(
        self, query: npt.ArrayLike, k: int = 1
    ) -> tuple[npt.NDArray[np.int32], npt.NDArray[np.int32], npt.NDArray[np.float32]]: ...

class Runtime:
    num_demos: int
    num_features: int
    index_kind: str  # "exact_cosine" | "faiss_hnsw_flat" | "faiss_ivf_flat"
    demos_without_features: list[str]
    demo_objects: list[str]
    demos: list[dict]  # name, object, class, task, split, in the memory's order
    goal_conditioned: bool  # the aligner's manifest goal_conditioned
    has_encoder: bool
    @staticmethod
    def load(
        buffer: os.PathLike[str] | str,
        align_model: os.PathLike[str] | str,
        encoder_model: os.PathLike[str] | str | None,  # None: a non-goal aligner, no memory
        config: RuntimeConfig = ...,
    ) -> Runtime: ...
    def run_episode(self, robot: Robot, episode: int = 0, goal_demo: str = "") -> dict: ...
    def run_judged_episode(
        self,
        robot: Robot,
        episode: int = 0,
        seed: int = 0,
        settle_s: float | None = None,  # None: the C++ JudgedEpisodeOptions default
        goal_demo: str = "",  # a demo's name: the oracle goal, no retrieval
    ) -> dict: ...
    def set_interaction_policy(
        self, policy: Policy | None, config: PolicyRunConfig = ...
    ) -> None: ...  # BC-GUAPO: the policy after the alignment instead of the replay
    def set_safety_limits(self, limits: SafetyLimits) -> None: ...
    def check_catalog_seed(self, catalog_seed: int) -> None: ...

def fit_observation(
    image: RgbdImage, camera: CameraModel | None, height: int, width: int
) -> tuple[RgbdImage, CameraModel | None]: ...
def replay_trajectory(
    robot: Robot,
    twists: npt.ArrayLike,
    gripper: npt.ArrayLike,
    dt: float,
    limits: SafetyLimits | None = None,
) -> dict[str, object]: ...
def episode_seed(base: int, index: int) -> int: ...
def request_interrupt() -> None: ...
def clear_interrupt() -> None: ...
def interrupt_requested() -> bool: ...

# ---------------------------------------------------------------------------------------------
# sim (bindings/sim.cc). The MuJoCo tabletop world. Images are (rgb uint8 (H, W, 3), depth
# float32 (H, W) metres); SE(3) poses (4, 4) float64. One OpenGL back-end per process.
# ---------------------------------------------------------------------------------------------

class ObjectSpecParams:
    """ObjectSpec.params: a live str -> float mapping (assignments change the spec)."""

    def __getitem__(self, key: str) -> float: ...
    def __setitem__(self, key: str, value: float) -> None: ...
    def __delitem__(self, key: str) -> None: ...
    def __contains__(self, key: object) -> bool: ...
    def __len__(self) -> int: ...
    def __iter__(self) -> Iterator[str]: ...
    def keys(self) -> list[str]: ...
    def values(self) -> list[float]: ...
    def items(self) -> list[tuple[str, float]]: ...
    def get(self, key: str, default: float | None = None) -> float | None: ...

class ObjectSpec:
    name: str
    object_class: str
    task: str
    split: str
    mjcf_body: str
    mjcf_assets: str
    free_joint: bool
    held_body: str
    held_in_gripper: Pose4
    mjcf_world: str
    bottleneck_in_object: Pose4
    rotational_symmetry: int
    @property
    def params(self) -> ObjectSpecParams: ...
    @params.setter
    def params(self, value: ObjectSpecParams | dict[str, float]) -> None: ...
    catalog_seed: int | None  # the procedural catalog's seed; None for a user object
    def __init__(self) -> None: ...

class Catalog:
    def __init__(self) -> None: ...
    @staticmethod
    def procedural(seed: int = 0) -> Catalog: ...
    def objects(self) -> list[ObjectSpec]: ...
    def split(self, split: str) -> list[ObjectSpec]: ...
    def names(self) -> list[str]: ...
    def get(self, name: str) -> ObjectSpec: ...
    def add(self, spec: ObjectSpec) -> None: ...
    def __contains__(self, name: str) -> bool: ...
    def __len__(self) -> int: ...

def catalog_object(name: str, catalog_seed: int = 0) -> ObjectSpec: ...
def load_user_object(spec_path: str | os.PathLike[str]) -> ObjectSpec: ...
def resolve_objects(items: list[str], catalog_seed: int = 0) -> list[ObjectSpec]: ...
def default_gl_backend() -> str: ...

class GlBackend:
    EGL: GlBackend
    OSMESA: GlBackend

class GripperConfig:
    finger_length: float
    max_opening: float
    finger_kp: float
    finger_force: float
    palm_mass: float
    finger_mass: float
    weld_timeconst: float
    def __init__(self) -> None: ...

class WorldConfig:
    table_height: float
    start_height: float
    table_half_x: float
    table_half_y: float
    table_fill: float
    wrist_camera: CameraIntrinsics
    wrist_camera_offset: npt.NDArray[np.float64]
    third_person_camera: CameraIntrinsics
    physics_dt: float
    gripper: GripperConfig
    object_x_range: float
    object_y_range: float
    object_yaw_range: float
    settle_time: float
    shadows: bool
    offsamples: int
    shadow_size: int
    def __init__(self) -> None: ...

def wrist_camera_position(ee: Pose4, config: WorldConfig = ...) -> npt.NDArray[np.float64]: ...

class ObjectPlacement:
    x: float
    y: float
    theta: float
    def __init__(self, x: float = 0.0, y: float = 0.0, theta: float = 0.0) -> None: ...

class World:
    def __init__(
        self,
        object: str | ObjectSpec | None = None,
        config: WorldConfig = ...,
        catalog_seed: int = 0,
    ) -> None: ...
    @staticmethod
    def build_mjcf(object: ObjectSpec, config: WorldConfig = ...) -> str: ...
    def reset(self, seed: int) -> ObjectPlacement: ...
    def reset_to(self, placement: ObjectPlacement) -> None: ...
    def step(self, n: int = 1) -> None: ...
    def forward(self) -> None: ...
    @property
    def time(self) -> float: ...
    @property
    def dt(self) -> float: ...
    def ee_pose(self) -> Pose4: ...
    def gripper_pose(self) -> npt.NDArray[np.float64]: ...
    def mocap_pose(self) -> npt.NDArray[np.float64]: ...
    def set_mocap_pose(self, T: npt.ArrayLike) -> None: ...
    def teleport_gripper(self, T: npt.ArrayLike) -> None: ...
    def set_gripper_command(self, command: float) -> None: ...
    @property
    def gripper_command(self) -> float: ...
    @property
    def gripper_opening(self) -> float: ...
    def start_pose(self) -> Pose4: ...
    def camera_pose(self, camera: str) -> npt.NDArray[np.float64]: ...
    @property
    def has_object(self) -> bool: ...
    @property
    def has_held(self) -> bool: ...
    def object_pose(self) -> Pose4: ...
    def object_pose_matrix(self) -> npt.NDArray[np.float64]: ...
    @property
    def placement(self) -> ObjectPlacement: ...
    def body_pose(self, name: str) -> npt.NDArray[np.float64]: ...
    def site_position(self, name: str) -> npt.NDArray[np.float64]: ...
    def joint_position(self, name: str) -> float: ...
    def joint_velocity(self, name: str) -> float: ...
    def in_contact(self, a: str, b: str = "", subtree: bool = True) -> bool: ...
    def contact_force(self, a: str, b: str) -> float: ...
    def workspace(
        self, margin: float = 0.05
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    @property
    def table_height(self) -> float: ...
    @property
    def table_half_extents(self) -> tuple[float, float]: ...
    @property
    def config(self) -> WorldConfig: ...
    @property
    def object(self) -> ObjectSpec: ...
    @property
    def mjcf(self) -> str: ...

RgbDepth = tuple[npt.NDArray[np.uint8], npt.NDArray[np.float32]]

class Renderer:
    def __init__(self, world: World, backend: str = "") -> None: ...
    @property
    def backend(self) -> str: ...
    def render(self, world: World, camera: str, height: int, width: int) -> RgbDepth: ...
    def render_wrist(self, world: World) -> RgbDepth: ...
    def render_third_person(self, world: World) -> RgbDepth: ...

class SimRobotConfig:
    max_linear_speed: float
    max_angular_speed: float
    position_tolerance: float
    angle_tolerance: float
    settle_timeout: float
    settle_speed: float
    workspace_margin: float
    gripper_timeout: float
    gripper_settle_speed: float
    def __init__(self) -> None: ...

class SimRobot(Robot):
    def __init__(
        self, world: World, renderer: Renderer | None = None, config: SimRobotConfig = ...
    ) -> None: ...
    @property
    def world(self) -> World: ...
    @property
    def renderer(self) -> Renderer: ...
    @property
    def config(self) -> SimRobotConfig: ...
    @property
    def last_motion_time(self) -> float: ...
    def observe_arrays(self) -> RgbDepth: ...
    def wait(self, seconds: float) -> None: ...
    def record(self, video: VideoRecorder | None, fps: float = 30.0) -> None: ...
    def move_to_matrix(self, T: npt.ArrayLike) -> MoveResult: ...
    def hand_step(self, pose: npt.ArrayLike, gripper: float, dt: float) -> MoveResult: ...

def sim_scripted_hand(
    robot: SimRobot, phase: str, dt: float = 0.05
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], float]: ...

class VideoConfig:
    fps: float
    panel_height: int
    def __init__(self) -> None: ...

class VideoRecorder:
    def __init__(
        self, path: str | os.PathLike[str], fps: float = ..., panel_height: int = ...
    ) -> None: ...  # defaults: VideoConfig()
    def capture(self, world: World, renderer: Renderer) -> None: ...
    def close(self) -> None: ...
    @property
    def frames(self) -> int: ...
    @property
    def path(self) -> pathlib.Path: ...

# ---------------------------------------------------------------------------------------------
# sim content (bindings/sim_catalog_bindings.h, helper "catalog"): tasks, demonstrator,
# collection (Algorithm 1) and the catalog contact sheet's views.
def sim_training_classes() -> list[str]: ...
def sim_unseen_classes() -> list[str]: ...
def sim_bottleneck_in_world(world: World) -> Pose4: ...
def sim_measure_replay(
    spec: ObjectSpec, poses: int = 10, demo_seed: int = 0, first_seed: int = 1000
) -> dict[str, object]: ...
def sim_object_views(
    spec: ObjectSpec, seed: int = 0
) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.uint8]]: ...
def sim_collect_object_to_buffer(
    spec: ObjectSpec,
    buffer_dir: str | os.PathLike[str],
    observations: int = 1000,
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
    frames: bool = True,
    placement: int = 0,
    approach: bool = True,
) -> dict[str, object]: ...
