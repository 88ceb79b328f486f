from google.protobuf.internal import containers as _containers
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class ProtocolVersion(_message.Message):
    __slots__ = ("major", "minor")
    MAJOR_FIELD_NUMBER: _ClassVar[int]
    MINOR_FIELD_NUMBER: _ClassVar[int]
    major: int
    minor: int
    def __init__(self, major: _Optional[int] = ..., minor: _Optional[int] = ...) -> None: ...

class Empty(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...

class Pose4(_message.Message):
    __slots__ = ("x", "y", "z", "theta")
    X_FIELD_NUMBER: _ClassVar[int]
    Y_FIELD_NUMBER: _ClassVar[int]
    Z_FIELD_NUMBER: _ClassVar[int]
    THETA_FIELD_NUMBER: _ClassVar[int]
    x: float
    y: float
    z: float
    theta: float
    def __init__(self, x: _Optional[float] = ..., y: _Optional[float] = ..., z: _Optional[float] = ..., theta: _Optional[float] = ...) -> None: ...

class Twist(_message.Message):
    __slots__ = ("vx", "vy", "vz", "wx", "wy", "wz")
    VX_FIELD_NUMBER: _ClassVar[int]
    VY_FIELD_NUMBER: _ClassVar[int]
    VZ_FIELD_NUMBER: _ClassVar[int]
    WX_FIELD_NUMBER: _ClassVar[int]
    WY_FIELD_NUMBER: _ClassVar[int]
    WZ_FIELD_NUMBER: _ClassVar[int]
    vx: float
    vy: float
    vz: float
    wx: float
    wy: float
    wz: float
    def __init__(self, vx: _Optional[float] = ..., vy: _Optional[float] = ..., vz: _Optional[float] = ..., wx: _Optional[float] = ..., wy: _Optional[float] = ..., wz: _Optional[float] = ...) -> None: ...

class Vec3(_message.Message):
    __slots__ = ("x", "y", "z")
    X_FIELD_NUMBER: _ClassVar[int]
    Y_FIELD_NUMBER: _ClassVar[int]
    Z_FIELD_NUMBER: _ClassVar[int]
    x: float
    y: float
    z: float
    def __init__(self, x: _Optional[float] = ..., y: _Optional[float] = ..., z: _Optional[float] = ...) -> None: ...

class CameraModel(_message.Message):
    __slots__ = ("height", "width", "fx", "fy", "cx", "cy", "offset_x_m", "offset_y_m")
    HEIGHT_FIELD_NUMBER: _ClassVar[int]
    WIDTH_FIELD_NUMBER: _ClassVar[int]
    FX_FIELD_NUMBER: _ClassVar[int]
    FY_FIELD_NUMBER: _ClassVar[int]
    CX_FIELD_NUMBER: _ClassVar[int]
    CY_FIELD_NUMBER: _ClassVar[int]
    OFFSET_X_M_FIELD_NUMBER: _ClassVar[int]
    OFFSET_Y_M_FIELD_NUMBER: _ClassVar[int]
    height: int
    width: int
    fx: float
    fy: float
    cx: float
    cy: float
    offset_x_m: float
    offset_y_m: float
    def __init__(self, height: _Optional[int] = ..., width: _Optional[int] = ..., fx: _Optional[float] = ..., fy: _Optional[float] = ..., cx: _Optional[float] = ..., cy: _Optional[float] = ..., offset_x_m: _Optional[float] = ..., offset_y_m: _Optional[float] = ...) -> None: ...

class InfoReply(_message.Message):
    __slots__ = ("version", "driver", "image_height", "image_width", "camera", "depth_unit_m", "workspace_min", "workspace_max", "max_linear_speed", "max_angular_speed", "max_linear_accel", "capabilities", "deadman_ms", "max_yaw_turn")
    VERSION_FIELD_NUMBER: _ClassVar[int]
    DRIVER_FIELD_NUMBER: _ClassVar[int]
    IMAGE_HEIGHT_FIELD_NUMBER: _ClassVar[int]
    IMAGE_WIDTH_FIELD_NUMBER: _ClassVar[int]
    CAMERA_FIELD_NUMBER: _ClassVar[int]
    DEPTH_UNIT_M_FIELD_NUMBER: _ClassVar[int]
    WORKSPACE_MIN_FIELD_NUMBER: _ClassVar[int]
    WORKSPACE_MAX_FIELD_NUMBER: _ClassVar[int]
    MAX_LINEAR_SPEED_FIELD_NUMBER: _ClassVar[int]
    MAX_ANGULAR_SPEED_FIELD_NUMBER: _ClassVar[int]
    MAX_LINEAR_ACCEL_FIELD_NUMBER: _ClassVar[int]
    CAPABILITIES_FIELD_NUMBER: _ClassVar[int]
    DEADMAN_MS_FIELD_NUMBER: _ClassVar[int]
    MAX_YAW_TURN_FIELD_NUMBER: _ClassVar[int]
    version: ProtocolVersion
    driver: str
    image_height: int
    image_width: int
    camera: CameraModel
    depth_unit_m: float
    workspace_min: Vec3
    workspace_max: Vec3
    max_linear_speed: float
    max_angular_speed: float
    max_linear_accel: float
    capabilities: _containers.RepeatedScalarFieldContainer[str]
    deadman_ms: int
    max_yaw_turn: float
    def __init__(self, version: _Optional[_Union[ProtocolVersion, _Mapping]] = ..., driver: _Optional[str] = ..., image_height: _Optional[int] = ..., image_width: _Optional[int] = ..., camera: _Optional[_Union[CameraModel, _Mapping]] = ..., depth_unit_m: _Optional[float] = ..., workspace_min: _Optional[_Union[Vec3, _Mapping]] = ..., workspace_max: _Optional[_Union[Vec3, _Mapping]] = ..., max_linear_speed: _Optional[float] = ..., max_angular_speed: _Optional[float] = ..., max_linear_accel: _Optional[float] = ..., capabilities: _Optional[_Iterable[str]] = ..., deadman_ms: _Optional[int] = ..., max_yaw_turn: _Optional[float] = ...) -> None: ...

class StatusReply(_message.Message):
    __slots__ = ("version",)
    VERSION_FIELD_NUMBER: _ClassVar[int]
    version: ProtocolVersion
    def __init__(self, version: _Optional[_Union[ProtocolVersion, _Mapping]] = ...) -> None: ...

class ObserveReply(_message.Message):
    __slots__ = ("version", "height", "width", "rgb", "depth", "robot_time_s", "pose_at_capture")
    VERSION_FIELD_NUMBER: _ClassVar[int]
    HEIGHT_FIELD_NUMBER: _ClassVar[int]
    WIDTH_FIELD_NUMBER: _ClassVar[int]
    RGB_FIELD_NUMBER: _ClassVar[int]
    DEPTH_FIELD_NUMBER: _ClassVar[int]
    ROBOT_TIME_S_FIELD_NUMBER: _ClassVar[int]
    POSE_AT_CAPTURE_FIELD_NUMBER: _ClassVar[int]
    version: ProtocolVersion
    height: int
    width: int
    rgb: bytes
    depth: bytes
    robot_time_s: float
    pose_at_capture: Pose4
    def __init__(self, version: _Optional[_Union[ProtocolVersion, _Mapping]] = ..., height: _Optional[int] = ..., width: _Optional[int] = ..., rgb: _Optional[bytes] = ..., depth: _Optional[bytes] = ..., robot_time_s: _Optional[float] = ..., pose_at_capture: _Optional[_Union[Pose4, _Mapping]] = ...) -> None: ...

class PoseReply(_message.Message):
    __slots__ = ("version", "pose")
    VERSION_FIELD_NUMBER: _ClassVar[int]
    POSE_FIELD_NUMBER: _ClassVar[int]
    version: ProtocolVersion
    pose: Pose4
    def __init__(self, version: _Optional[_Union[ProtocolVersion, _Mapping]] = ..., pose: _Optional[_Union[Pose4, _Mapping]] = ...) -> None: ...

class MoveResult(_message.Message):
    __slots__ = ("ok", "reason", "executed_pose", "executed_twist")
    OK_FIELD_NUMBER: _ClassVar[int]
    REASON_FIELD_NUMBER: _ClassVar[int]
    EXECUTED_POSE_FIELD_NUMBER: _ClassVar[int]
    EXECUTED_TWIST_FIELD_NUMBER: _ClassVar[int]
    ok: bool
    reason: str
    executed_pose: Pose4
    executed_twist: Twist
    def __init__(self, ok: _Optional[bool] = ..., reason: _Optional[str] = ..., executed_pose: _Optional[_Union[Pose4, _Mapping]] = ..., executed_twist: _Optional[_Union[Twist, _Mapping]] = ...) -> None: ...

class MoveReply(_message.Message):
    __slots__ = ("version", "result")
    VERSION_FIELD_NUMBER: _ClassVar[int]
    RESULT_FIELD_NUMBER: _ClassVar[int]
    version: ProtocolVersion
    result: MoveResult
    def __init__(self, version: _Optional[_Union[ProtocolVersion, _Mapping]] = ..., result: _Optional[_Union[MoveResult, _Mapping]] = ...) -> None: ...

class MoveToRequest(_message.Message):
    __slots__ = ("target_world",)
    TARGET_WORLD_FIELD_NUMBER: _ClassVar[int]
    target_world: Pose4
    def __init__(self, target_world: _Optional[_Union[Pose4, _Mapping]] = ...) -> None: ...

class MoveByRequest(_message.Message):
    __slots__ = ("displacement_ee",)
    DISPLACEMENT_EE_FIELD_NUMBER: _ClassVar[int]
    displacement_ee: Pose4
    def __init__(self, displacement_ee: _Optional[_Union[Pose4, _Mapping]] = ...) -> None: ...

class TwistRequest(_message.Message):
    __slots__ = ("twist_ee", "dt")
    TWIST_EE_FIELD_NUMBER: _ClassVar[int]
    DT_FIELD_NUMBER: _ClassVar[int]
    twist_ee: Twist
    dt: float
    def __init__(self, twist_ee: _Optional[_Union[Twist, _Mapping]] = ..., dt: _Optional[float] = ...) -> None: ...

class StreamTwistsReply(_message.Message):
    __slots__ = ("version", "result", "applied")
    VERSION_FIELD_NUMBER: _ClassVar[int]
    RESULT_FIELD_NUMBER: _ClassVar[int]
    APPLIED_FIELD_NUMBER: _ClassVar[int]
    version: ProtocolVersion
    result: MoveResult
    applied: int
    def __init__(self, version: _Optional[_Union[ProtocolVersion, _Mapping]] = ..., result: _Optional[_Union[MoveResult, _Mapping]] = ..., applied: _Optional[int] = ...) -> None: ...

class GripperRequest(_message.Message):
    __slots__ = ("command",)
    COMMAND_FIELD_NUMBER: _ClassVar[int]
    command: float
    def __init__(self, command: _Optional[float] = ...) -> None: ...

class Transform(_message.Message):
    __slots__ = ("x", "y", "z", "qw", "qx", "qy", "qz")
    X_FIELD_NUMBER: _ClassVar[int]
    Y_FIELD_NUMBER: _ClassVar[int]
    Z_FIELD_NUMBER: _ClassVar[int]
    QW_FIELD_NUMBER: _ClassVar[int]
    QX_FIELD_NUMBER: _ClassVar[int]
    QY_FIELD_NUMBER: _ClassVar[int]
    QZ_FIELD_NUMBER: _ClassVar[int]
    x: float
    y: float
    z: float
    qw: float
    qx: float
    qy: float
    qz: float
    def __init__(self, x: _Optional[float] = ..., y: _Optional[float] = ..., z: _Optional[float] = ..., qw: _Optional[float] = ..., qx: _Optional[float] = ..., qy: _Optional[float] = ..., qz: _Optional[float] = ...) -> None: ...

class TeachModeRequest(_message.Message):
    __slots__ = ("on",)
    ON_FIELD_NUMBER: _ClassVar[int]
    on: bool
    def __init__(self, on: _Optional[bool] = ...) -> None: ...

class TeachReply(_message.Message):
    __slots__ = ("version", "pose_world", "gripper", "robot_time_s", "button")
    VERSION_FIELD_NUMBER: _ClassVar[int]
    POSE_WORLD_FIELD_NUMBER: _ClassVar[int]
    GRIPPER_FIELD_NUMBER: _ClassVar[int]
    ROBOT_TIME_S_FIELD_NUMBER: _ClassVar[int]
    BUTTON_FIELD_NUMBER: _ClassVar[int]
    version: ProtocolVersion
    pose_world: Transform
    gripper: float
    robot_time_s: float
    button: bool
    def __init__(self, version: _Optional[_Union[ProtocolVersion, _Mapping]] = ..., pose_world: _Optional[_Union[Transform, _Mapping]] = ..., gripper: _Optional[float] = ..., robot_time_s: _Optional[float] = ..., button: _Optional[bool] = ...) -> None: ...

class GripperStateReply(_message.Message):
    __slots__ = ("version", "holding", "width_m")
    VERSION_FIELD_NUMBER: _ClassVar[int]
    HOLDING_FIELD_NUMBER: _ClassVar[int]
    WIDTH_M_FIELD_NUMBER: _ClassVar[int]
    version: ProtocolVersion
    holding: bool
    width_m: float
    def __init__(self, version: _Optional[_Union[ProtocolVersion, _Mapping]] = ..., holding: _Optional[bool] = ..., width_m: _Optional[float] = ...) -> None: ...

class NowReply(_message.Message):
    __slots__ = ("version", "robot_time_s")
    VERSION_FIELD_NUMBER: _ClassVar[int]
    ROBOT_TIME_S_FIELD_NUMBER: _ClassVar[int]
    version: ProtocolVersion
    robot_time_s: float
    def __init__(self, version: _Optional[_Union[ProtocolVersion, _Mapping]] = ..., robot_time_s: _Optional[float] = ...) -> None: ...

class ResetRequest(_message.Message):
    __slots__ = ("seed",)
    SEED_FIELD_NUMBER: _ClassVar[int]
    seed: int
    def __init__(self, seed: _Optional[int] = ...) -> None: ...

class JudgeRequest(_message.Message):
    __slots__ = ("settle", "settle_s")
    SETTLE_FIELD_NUMBER: _ClassVar[int]
    SETTLE_S_FIELD_NUMBER: _ClassVar[int]
    settle: bool
    settle_s: float
    def __init__(self, settle: _Optional[bool] = ..., settle_s: _Optional[float] = ...) -> None: ...

class TaskOutcomeReply(_message.Message):
    __slots__ = ("version", "success", "progress", "detail", "object", "split", "task")
    VERSION_FIELD_NUMBER: _ClassVar[int]
    SUCCESS_FIELD_NUMBER: _ClassVar[int]
    PROGRESS_FIELD_NUMBER: _ClassVar[int]
    DETAIL_FIELD_NUMBER: _ClassVar[int]
    OBJECT_FIELD_NUMBER: _ClassVar[int]
    SPLIT_FIELD_NUMBER: _ClassVar[int]
    TASK_FIELD_NUMBER: _ClassVar[int]
    version: ProtocolVersion
    success: bool
    progress: float
    detail: str
    object: str
    split: str
    task: str
    def __init__(self, version: _Optional[_Union[ProtocolVersion, _Mapping]] = ..., success: _Optional[bool] = ..., progress: _Optional[float] = ..., detail: _Optional[str] = ..., object: _Optional[str] = ..., split: _Optional[str] = ..., task: _Optional[str] = ...) -> None: ...

class HandRequest(_message.Message):
    __slots__ = ("phase", "realtime_factor")
    PHASE_FIELD_NUMBER: _ClassVar[int]
    REALTIME_FACTOR_FIELD_NUMBER: _ClassVar[int]
    phase: str
    realtime_factor: float
    def __init__(self, phase: _Optional[str] = ..., realtime_factor: _Optional[float] = ...) -> None: ...

class HandReply(_message.Message):
    __slots__ = ("version", "result", "steps", "seconds")
    VERSION_FIELD_NUMBER: _ClassVar[int]
    RESULT_FIELD_NUMBER: _ClassVar[int]
    STEPS_FIELD_NUMBER: _ClassVar[int]
    SECONDS_FIELD_NUMBER: _ClassVar[int]
    version: ProtocolVersion
    result: MoveResult
    steps: int
    seconds: float
    def __init__(self, version: _Optional[_Union[ProtocolVersion, _Mapping]] = ..., result: _Optional[_Union[MoveResult, _Mapping]] = ..., steps: _Optional[int] = ..., seconds: _Optional[float] = ...) -> None: ...
