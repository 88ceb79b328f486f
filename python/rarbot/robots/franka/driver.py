"""A Franka FR3 (or Panda) through franky (libfranka) as a ``rarbot._core.Robot``.

Frames. franky reports the TCP pose ``O_T_EE`` (``current_cartesian_state.pose.end_effector_
pose``) in the arm's base frame O; rarbot works in a world frame W (``base_in_world``: the base
in W, x, y, z, yaw) and in its end-effector frame E: the TCP turned by ``e_yaw_in_tcp`` about
z (rarbot's fingers close along x_E, the Franka Hand's along the TCP's y) and raised by
``e_above_tcp_m`` (rarbot's E origin is the finger base). So T_WE = T_WO · O_T_EE · TCP_T_E,
and ``ee_pose()`` is its 4-DoF projection; ``connect()`` refuses a hand tilted more than
``tilt_tolerance_deg`` from pointing down, naming the tilt.

Motions. ``move_to`` / ``move_by`` are franky ``CartesianMotion``s (absolute, in O), slowed by a
relative dynamics factor. ``apply_twist`` turns rarbot's end-effector twist (v, w in E) into the
base-frame velocity of E's origin (v_O = R_OE v, w_O = R_OE w) and commands a
``CartesianVelocityMotion`` for E (franky's ``ee_frame``) lasting dt + ``twist_overlap_s``,
asynchronously: the next twist preempts it before it ends, so a streamed replay never stops
between twists, and a stream that ends stops within the overlap. Waits are in robot time
(``now()``), so a simulator slower than real time replays the same trajectory.

Errors. A libfranka ``ControlException`` (reflexes: collisions, limits, discontinuities)
becomes a failure "reflex: ...", a ``NetworkException`` "connection lost: ..." (and every
later motion fails the same way at once), an interrupted motion "stopped"; ``stop()`` never
throws. The next motion after a reflex calls franky's automatic error recovery first."""

from __future__ import annotations

import contextlib
import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from rarbot import _core, geometry
from rarbot.robots.franka import _ipc

log = logging.getLogger("rarbot.robots.franka")
# Closed empty, the Franka Hand's fingers stop about 1.6 mm apart (franky-sim); anything held keeps
# them wider (a bread slice: ~10 mm).
HOLDING_MIN_WIDTH_M = 0.003

# franky's Cartesian limits at dynamics factor 1 (franky 2.0 Robot.translation_velocity_limit
# etc.); the factors below are fractions of these.
FRANKY_MAX_LINEAR_SPEED = 1.7  # m/s
FRANKY_MAX_ANGULAR_SPEED = 2.5  # rad/s
FRANKY_MAX_LINEAR_ACCEL = 13.0  # m/s^2
# The last joint's range (the Panda's; the FR3's is +-3.0159 rad) less a margin for the model
# below: rarbot's yaw is free over the circle, the hand's is not.
WRIST_LIMIT_RAD = 2.8973 - 0.25
# A Cartesian motion turns the hand the short way (slerp): longer turns are split into parts.
MAX_TURN_PER_MOTION_RAD = 1.5
# The reach: the wrist (WRIST_ABOVE_E_M above E with the hand down) at most REACH_M from the
# shoulder (SHOULDER_ABOVE_BASE_M above the base). franky-sim's inverse kinematics, sent past
# it, stretch the arm and tilt the hand (a target 0.86 m out ended 80-160 mm short and tilted
# 2-14 deg, the next moves then went further astray); targets out to 0.75 m were reached.
SHOULDER_ABOVE_BASE_M = 0.333
WRIST_ABOVE_E_M = 0.165  # E -> flange 0.058, flange -> the wrist's axes 0.107
REACH_M = 0.79


class FrankaError(RuntimeError):
    """A franka driver error a person can act on (the message says what and how)."""


@dataclass
class FrankaConfig:
    robot_ip: str = "127.0.0.1"
    # libfranka's RealtimeConfig.Enforce: refuse to run without a real-time kernel. False
    # (Ignore) works on a stock kernel with more jitter; franky-sim needs False.
    realtime_kernel: bool = False
    has_gripper: bool = True
    # The base in rarbot's world (x, y, z, yaw); None: the franka-sim scene's, else identity.
    base_in_world: tuple[float, float, float, float] | None = None
    e_yaw_in_tcp: float = _ipc.E_YAW_IN_TCP  # rad
    e_above_tcp_m: float = _ipc.E_ABOVE_TCP_M  # m
    tilt_tolerance_deg: float = 10.0
    # World-frame box for E's origin; None: the franka-sim scene's (a real arm: none, and
    # rarbot-deploy then asks for --workspace).
    workspace_min: tuple[float, float, float] | None = None
    workspace_max: tuple[float, float, float] | None = None
    dynamics_factor: float = 0.15  # of franky's limits, for move_to / move_by
    # Twists are clipped to these (stated in info()); franky's factor is set so that its own
    # limits are at least these.
    max_linear_speed: float = 0.4  # m/s
    max_angular_speed: float = 1.0  # rad/s
    max_linear_accel: float = 5.0  # m/s^2
    twist_overlap_s: float = 0.03  # a twist motion lasts dt + this, so the next preempts it
    stream_entry_timeout_s: float = 0.3  # robot time to hold the hand entering velocity mode
    # Feedback of a twist stream onto the integral of its twists (1/s), and its bounds.
    twist_feedback_gain: float = 20.0
    twist_feedback_max_m_s: float = 0.1
    twist_feedback_max_rad_s: float = 0.3
    motion_timeout_s: float = 60.0  # wall clock, for one blocking move
    position_tolerance_m: float = 0.005  # a finished move_to further than this is a failure
    gripper_speed: float = 0.05  # m/s
    gripper_force: float = 40.0  # N, grasps (command > grasp_above)
    grasp_above: float = 0.5  # commands above this grasp with force, below move to a width

    def validate(self) -> None:
        def need(ok: bool, name: str, expected: str, value: Any) -> None:
            if not ok:
                raise ValueError(f"FrankaConfig.{name}: expected {expected}, got {value!r}")

        need(bool(self.robot_ip), "robot_ip", "the arm's FCI address", self.robot_ip)
        need(0 < self.dynamics_factor <= 1, "dynamics_factor", "in (0, 1]", self.dynamics_factor)
        for name in ("max_linear_speed", "max_angular_speed", "max_linear_accel"):
            need(getattr(self, name) > 0, name, "> 0", getattr(self, name))
        need(
            self.max_linear_speed <= FRANKY_MAX_LINEAR_SPEED,
            "max_linear_speed",
            f"<= {FRANKY_MAX_LINEAR_SPEED} m/s (franky's limit)",
            self.max_linear_speed,
        )
        need(
            self.max_angular_speed <= FRANKY_MAX_ANGULAR_SPEED,
            "max_angular_speed",
            f"<= {FRANKY_MAX_ANGULAR_SPEED} rad/s",
            self.max_angular_speed,
        )
        need(
            0 < self.twist_overlap_s <= 0.5,
            "twist_overlap_s",
            "in (0, 0.5] s",
            self.twist_overlap_s,
        )
        need(
            0 < self.tilt_tolerance_deg < 90,
            "tilt_tolerance_deg",
            "in (0, 90)",
            self.tilt_tolerance_deg,
        )
        need(
            (self.workspace_min is None) == (self.workspace_max is None),
            "workspace_min/workspace_max",
            "both or neither",
            (self.workspace_min, self.workspace_max),
        )


def _failure(reason: str) -> Any:
    return _core.MoveResult.failure(reason)


class FrankaDriver(_core.Robot):
    """The arm (franky) plus a wrist camera (``cameras.Camera``, or None: observe() refuses)."""

    def __init__(self, config: FrankaConfig | None = None, camera: Any = None) -> None:
        super().__init__()
        self.config = config or FrankaConfig()
        self.config.validate()
        self.camera = camera
        self._franky: Any = None
        self._robot: Any = None
        self._gripper: Any = None
        self._max_width = 0.08
        self._stop_requested = threading.Event()
        self._lost: str | None = None  # why the connection is gone
        self._velocity_active = False
        self._twist_until = 0.0  # robot time the last twist's motion ends
        self._pose_mode = True  # the last libfranka motion was a pose motion
        self._twist_ref: np.ndarray | None = None  # T_OE the twists so far integrate to
        self._teach = False
        # The last gripper command (0 open .. 1 closed): what teach mode records. The measured
        # opening of a hand closed on a 7 cm can is 0.12, not the command 1 that grasped it.
        self._gripper_cmd: float | None = None
        self._gripper_future: Any = None  # hand_follow's asynchronous gripper command
        self._last_time = (0.0, time.monotonic())
        self._T_WO = np.eye(4)
        self._T_OW = np.eye(4)
        self._TCP_T_E = np.eye(4)
        self._E_T_TCP = np.eye(4)
        self._image_size = (0, 0)
        self._set_frames()

    # -- life cycle --------------------------------------------------------------------------
    def _set_frames(self) -> None:
        c = self.config
        base = c.base_in_world or (0.0, 0.0, 0.0, 0.0)
        self._T_WO = geometry.yaw_frame_to_se3(geometry.Pose4(*base))
        self._T_OW = np.linalg.inv(self._T_WO)
        self._TCP_T_E = geometry.yaw_frame_to_se3(
            geometry.Pose4(0.0, 0.0, -c.e_above_tcp_m, c.e_yaw_in_tcp)
        )
        self._E_T_TCP = np.linalg.inv(self._TCP_T_E)

    def _adopt_scene(self) -> None:
        """With the franka-sim camera: take the scene's base, workspace and hand geometry
        where the config leaves them open, and refuse a config that contradicts the scene."""
        info = getattr(self.camera, "scene_info", None)
        if not info:
            return
        c = self.config
        if c.base_in_world is None:
            c.base_in_world = tuple(info["base_in_world"])  # type: ignore[assignment]
        elif not np.allclose(c.base_in_world, info["base_in_world"], atol=1e-6):
            raise FrankaError(
                f"base_in_world: {c.base_in_world} differs from the franka-sim scene's "
                f"{tuple(info['base_in_world'])} (leave it out with --camera sim)"
            )
        for name in ("e_yaw_in_tcp", "e_above_tcp_m"):
            if abs(getattr(c, name) - float(info[name])) > 1e-9:
                raise FrankaError(
                    f"{name}: {getattr(c, name)} differs from the franka-sim scene's {info[name]}"
                )
        if c.workspace_min is None:
            c.workspace_min = tuple(info["workspace_min"])  # type: ignore[assignment]
            c.workspace_max = tuple(info["workspace_max"])  # type: ignore[assignment]
        self._set_frames()

    def connect(self) -> None:
        import franky

        self._franky = franky
        c = self.config
        if self._robot is not None and not self._lost:
            # Connected already (`rarbot robot serve` connects at start, then every client's
            # Connect arrives here): libfranka takes one connection per arm, and a second
            # franky.Robot to the same arm blocks.
            self.check_pointing_down()
            return
        if self.camera is not None:
            self.camera.connect()
            self._adopt_scene()
        realtime = (
            franky.RealtimeConfig.Enforce if c.realtime_kernel else franky.RealtimeConfig.Ignore
        )
        try:
            self._robot = franky.Robot(c.robot_ip, realtime_config=realtime)
            if self._robot.has_errors:
                self._robot.recover_from_errors()
            if c.has_gripper:
                self._gripper = franky.Gripper(c.robot_ip)
                self._max_width = float(self._gripper.max_width) or 0.08
        except franky.RealtimeException as exc:
            raise FrankaError(
                f"robot {c.robot_ip}: libfranka needs a real-time kernel ({exc}); install "
                f"one (docs/franka.md) or serve without --realtime-kernel"
            ) from exc
        except (franky.NetworkException, franky.IncompatibleVersionException) as exc:
            raise FrankaError(
                f"robot {c.robot_ip}: cannot connect through libfranka ({type(exc).__name__}: "
                f"{exc}); is FCI enabled in Desk and the address right (franky-sim: 127.0.0.1)?"
            ) from exc
        self._lost = None
        self.check_pointing_down()
        if self.camera is not None:
            frame = self.camera.capture()
            self._image_size = frame.rgb.shape[:2]

    def disconnect(self) -> None:
        self.stop()
        if self.camera is not None:
            try:
                self.camera.close()
            except Exception as exc:  # closing never hides the caller's own error
                log.warning("camera close: %s", exc)
        # franky closes libfranka's connection when the objects go.
        self._robot = None
        self._gripper = None

    # -- state -------------------------------------------------------------------------------
    def _require(self) -> Any:
        if self._robot is None:
            raise FrankaError("franka driver: not connected (call connect() first)")
        if self._lost:
            raise FrankaError(f"franka driver: connection lost: {self._lost}")
        return self._robot

    def _lose(self, exc: BaseException, what: str) -> str:
        self._lost = f"{what}: libfranka {type(exc).__name__}: {exc}"
        return self._lost

    def pose_matrix(self) -> np.ndarray:
        """T_WE (4x4, world) of the hand now."""
        robot = self._require()
        try:
            O_T_TCP = np.asarray(robot.current_cartesian_state.pose.end_effector_pose.matrix)
        except self._franky.NetworkException as exc:
            raise FrankaError(f"connection lost: {self._lose(exc, 'reading the pose')}") from exc
        return self._T_WO @ O_T_TCP @ self._TCP_T_E

    def tilt_deg(self) -> float:
        """Angle between z_E and the world's down direction."""
        z_e = self.pose_matrix()[:3, 2]
        return math.degrees(math.acos(max(-1.0, min(1.0, -float(z_e[2])))))

    def check_pointing_down(self) -> None:
        """Raises FrankaError naming the tilt when the hand is tilted beyond tolerance: rarbot's
        poses are 4-DoF (yaw only), so a tilted start would be projected silently."""
        tilt, tol = self.tilt_deg(), self.config.tilt_tolerance_deg
        if tilt > tol:
            raise FrankaError(
                f"the hand is tilted {tilt:.1f} deg from pointing down (tolerance {tol:.1f} deg, "
                f"FrankaConfig.tilt_tolerance_deg): guide the hand to point down and start again"
            )

    def ee_pose(self) -> Any:
        return geometry.end_effector_from_se3(self.pose_matrix())

    def now(self) -> float:
        try:
            t = float(self._require().state.time.to_sec())
        except Exception:  # the clock must not throw: wall time from the last reading on
            last, at = self._last_time
            return last + (time.monotonic() - at)
        self._last_time = (t, time.monotonic())
        return t

    def observe(self) -> Any:
        if self.camera is None:
            raise FrankaError(
                "franka driver: observe(): no camera (serve with --camera sim|realsense)"
            )
        frame = self.camera.capture()
        return _core.RgbdImage(frame.rgb, frame.depth)

    def info(self) -> Any:
        c = self.config
        i = _core.RobotInfo()
        i.driver = "franka"
        model = self.camera.camera_model() if self.camera is not None else None
        if model is not None:
            i.camera = model
            i.image_height, i.image_width = model.height, model.width
        elif self._image_size[0]:
            i.image_height, i.image_width = self._image_size
        i.depth_unit_m = float(getattr(self.camera, "depth_unit_m", 0.0) or 0.0)
        if c.workspace_min is not None and c.workspace_max is not None:
            i.workspace_min = tuple(c.workspace_min)
            i.workspace_max = tuple(c.workspace_max)
        i.max_linear_speed = c.max_linear_speed
        i.max_angular_speed = c.max_angular_speed
        i.max_linear_accel = c.max_linear_accel
        # The yaw turn from a taught pose that _wrist_waypoints accepts: a pose at the taught
        # yaw + d, its azimuth about the base changed by a, needs q7 = q7_b - d + a (the turn's
        # winding aside) within +-WRIST_LIMIT_RAD. Every |d| <= WRIST_LIMIT_RAD fits only when
        # the taught pose has q7_b = 0 and a = 0; in general one side has WRIST_LIMIT_RAD - |q7_b|
        # (franky-sim's home, at rarbot's yaw 0, has q7_b = -0.785) less the azimuth change of
        # the drawn poses (a few tenths of a rad). No static figure holds for every taught pose
        # (q7_b at the limit leaves 0 on one side), so this is the wrist's half range, the best
        # case, stated statically: from a pose taught with q7 near 0 every drawn yaw is reached
        # (the azimuth change aside);
        # from another, the poses past its real bound are still refused ("unreachable: yaw ...")
        # and collection skips them.
        i.max_yaw_turn = WRIST_LIMIT_RAD
        caps = ["gripper", "gripper_state"] if c.has_gripper else []
        if hasattr(_core, "TeachSample"):
            caps.append("teach_mode")
        if self.has_episode_control():
            caps.append("episode_control")
        i.capabilities = caps
        return i

    # -- motion ------------------------------------------------------------------------------
    def _factor(self, velocity: float, acceleration: float | None = None) -> Any:
        a = velocity if acceleration is None else acceleration
        return self._franky.RelativeDynamicsFactor(min(1.0, velocity), min(1.0, a), min(1.0, a))

    def _refuse(self, what: str) -> Any:
        if self._robot is None:
            return _failure(f"{what}: not connected")
        if self._lost:
            return _failure(f"connection lost: {self._lost}")
        if self._teach:
            return _failure(f"{what}: teach mode is on (the person moves the arm)")
        return None

    def _recover(self) -> None:
        robot = self._robot
        if robot.has_errors:
            log.warning("franka: recovering from errors before the next motion")
            robot.recover_from_errors()

    def _map_exception(self, exc: BaseException, what: str) -> Any:
        f = self._franky
        if self._stop_requested.is_set():
            return _failure(f"stopped: {what} interrupted by stop()")
        if isinstance(exc, f.NetworkException):
            return _failure(f"connection lost: {self._lose(exc, what)}")
        if isinstance(exc, f.ControlException):
            return _failure(f"reflex: {what}: libfranka ControlException: {exc}")
        if isinstance(exc, (f.CommandException, f.InvalidOperationException)):
            return _failure(f"rejected: {what}: libfranka {type(exc).__name__}: {exc}")
        return _failure(f"{what}: {type(exc).__name__}: {exc}")

    def _drain(self) -> None:
        """Lets a motion still running end (a twist runs on for its overlap; libfranka refuses
        to switch control signal types mid-motion) and takes what an earlier motion raised
        (the preemption a stop() causes), so it is not reported by the next motion."""
        self._velocity_active = False
        try:
            if not self._robot.join_motion(timeout=1.0):
                self._robot.stop()
                self._robot.join_motion(timeout=1.0)
        except Exception as exc:  # it belongs to the motion that ended, not to the next one
            log.info("franka: the previous motion ended with %s: %s", type(exc).__name__, exc)

    def _velocity(self, v_O: np.ndarray, w_O: np.ndarray, T_OE: np.ndarray, ms: int) -> Any:
        """A franky CartesianVelocityMotion giving E's origin the base-frame velocity v_O and
        the hand w_O, for `ms` (then franky ramps it down). franky commands the TCP: its
        velocity is E's plus w x (the lever from E to the TCP). (franky's own ee_frame does the
        same, but on franky-sim a velocity motion with an ee_frame right after a pose motion
        starts with a jump of millimetres.)"""
        c, f = self.config, self._franky
        lever = T_OE[:3, :3] @ self._E_T_TCP[:3, 3]
        factor = self._factor(
            max(
                c.max_linear_speed / FRANKY_MAX_LINEAR_SPEED,
                c.max_angular_speed / FRANKY_MAX_ANGULAR_SPEED,
            ),
            c.max_linear_accel / FRANKY_MAX_LINEAR_ACCEL,
        )
        return f.CartesianVelocityMotion(
            f.RobotVelocity(f.Twist(v_O + np.cross(w_O, lever), w_O)),
            duration=f.Duration(max(1, ms)),
            relative_dynamics_factor=factor,
        )

    def _pose_error(self, ref: np.ndarray, T_OE: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(position error, rotation vector) from T_OE to ref, both in the base frame."""
        rel = np.eye(4)
        rel[:3, :3] = ref[:3, :3] @ T_OE[:3, :3].T
        return ref[:3, 3] - T_OE[:3, 3], np.asarray(geometry.log_se3(rel))[3:]

    def _enter_velocity_mode(self) -> np.ndarray:
        """Switches libfranka from pose to velocity control before a stream, and holds the
        hand where it was. On franky-sim the first velocity motion after a pose motion springs
        back along the previous move by 1-5 % of it (measured: 2-12 mm); a zero-velocity
        motion takes that jump, a short velocity servo (same control mode, so no jump) takes
        the hand back, and the stream then starts where the pose motion ended. On a real arm
        the servo finds nothing to correct and ends at once (about 30 ms)."""
        c, robot = self.config, self._robot
        hold = self._T_OW @ self.pose_matrix()
        robot.move(self._velocity(np.zeros(3), np.zeros(3), hold, 20))
        deadline = self.now() + c.stream_entry_timeout_s
        while self.now() < deadline:
            T_OE = self._T_OW @ self.pose_matrix()
            e_p, e_w = self._pose_error(hold, T_OE)
            if (
                np.linalg.norm(e_p) < 5e-4 and np.linalg.norm(e_w) < 2e-3
            ):  # the stream's feedback takes the rest
                break
            v = np.clip(
                c.twist_feedback_gain * e_p, -c.twist_feedback_max_m_s, c.twist_feedback_max_m_s
            )
            w = np.clip(
                c.twist_feedback_gain * e_w, -c.twist_feedback_max_rad_s, c.twist_feedback_max_rad_s
            )
            robot.move(self._velocity(v, w, T_OE, 20), asynchronous=True)
            t0 = self.now()
            while self.now() < t0 + 0.01:
                time.sleep(0.0005)
        self._drain()
        self._pose_mode = False
        return hold

    def _run_pose_motion(self, O_T_TCP: np.ndarray, what: str, factor: float) -> Any:
        """A blocking franky CartesianMotion (the calling thread waits in franky, GIL
        released; stop() from another thread preempts it). None when it finished."""
        f, robot = self._franky, self._robot
        self._stop_requested.clear()
        timed_out = threading.Event()

        def on_timeout() -> None:
            timed_out.set()
            self.stop()

        timer = threading.Timer(self.config.motion_timeout_s, on_timeout)
        timer.daemon = True
        try:
            self._drain()
            self._recover()
            motion = f.CartesianMotion(
                f.RobotPose(f.Affine(O_T_TCP)), f.ReferenceType.Absolute, self._factor(factor)
            )
            timer.start()
            self._pose_mode = True
            robot.move(motion)
        except Exception as exc:
            if timed_out.is_set():
                return _failure(
                    f"timeout: {what} did not finish in {self.config.motion_timeout_s:.0f} s"
                )
            return self._map_exception(exc, what)
        finally:
            timer.cancel()
        if self._stop_requested.is_set():
            return _failure(f"stopped: {what} interrupted by stop()")
        return None

    def _in_workspace(self, p: Any) -> str | None:
        c = self.config
        if c.workspace_min is None or c.workspace_max is None:
            return None
        xyz = (p.x, p.y, p.z)
        if all(
            lo - 1e-9 <= v <= hi + 1e-9
            for v, lo, hi in zip(xyz, c.workspace_min, c.workspace_max, strict=True)
        ):
            return None
        return (
            f"outside the workspace: ({p.x:.3f}, {p.y:.3f}, {p.z:.3f}) not in "
            f"{tuple(round(v, 3) for v in c.workspace_min)}..{tuple(round(v, 3) for v in c.workspace_max)}"
        )

    def move_to(self, target_world: Any) -> Any:
        checked = _core.validate_pose4(target_world, "move_to: target")
        if not checked.ok:
            return checked
        # MoveResult's truth is its ok: failures are falsy, so compare with None.
        refused = self._refuse("move_to")
        if refused is not None:
            return refused
        outside = self._in_workspace(target_world)
        if outside is not None:
            return _failure(outside)
        try:
            waypoints = self._wrist_waypoints(target_world)
        except FrankaError as exc:
            return _failure(str(exc))
        before = self.pose_matrix()
        for waypoint in waypoints:
            T_WE = geometry.end_effector_to_se3(waypoint)
            failed = self._run_pose_motion(
                self._T_OW @ T_WE @ self._E_T_TCP, "move_to", self.config.dynamics_factor
            )
            if failed is not None:
                return failed
        tilt = self.tilt_deg()
        if tilt > self.config.tilt_tolerance_deg:
            # The inverse kinematics went astray (a target at the edge of the reach): back to
            # where the move started, so the next move starts from a hand pointing down.
            back = self._run_pose_motion(
                self._T_OW @ before @ self._E_T_TCP, "move_to (back)", self.config.dynamics_factor
            )
            return _failure(
                f"unreachable: move_to ended with the hand tilted {tilt:.1f} deg; "
                + ("moved back to the start of the move" if back is None else back.reason)
            )
        try:
            reached = self.ee_pose()
        except FrankaError as exc:
            return _failure(str(exc))
        error = float(np.linalg.norm(reached.translation() - target_world.translation()))
        if error > self.config.position_tolerance_m:
            return _failure(
                f"unreachable: move_to ended {error * 1000:.1f} mm from the target (tolerance "
                f"{self.config.position_tolerance_m * 1000:.1f} mm)"
            )
        result = _core.MoveResult.success()
        result.executed_pose = target_world
        return result

    def _wrist_waypoints(self, target: Any) -> list[Any]:
        """The poses a move_to passes through so that the last joint stays in its range.

        With the hand pointing down, its yaw is about the base-to-hand azimuth minus q7 (plus
        a constant): q7 after the move ~ q7 - dtheta + dazimuth. Of the turns that reach the
        target's yaw (d, d - 2 pi, d + 2 pi) the shortest that keeps |q7| within
        WRIST_LIMIT_RAD is taken, in parts of at most MAX_TURN_PER_MOTION_RAD (a Cartesian
        motion turns the short way, and a target across the wrist's limit sends franky's
        inverse kinematics off: on franky-sim a turn to -2.3 rad from the start pose ended
        with the hand tilted 97 deg). None reaching it: "unreachable", named."""
        robot = self._require()
        try:
            q7 = float(np.asarray(robot.state.q)[6])
        except self._franky.NetworkException as exc:
            raise FrankaError(f"connection lost: {self._lose(exc, 'reading the joints')}") from exc
        here = self.ee_pose()
        base = self.config.base_in_world or (0.0, 0.0, 0.0, 0.0)
        wrist = self._T_OW @ np.array([target.x, target.y, target.z + WRIST_ABOVE_E_M, 1.0])
        reach = float(np.linalg.norm(wrist[:3] - (0.0, 0.0, SHOULDER_ABOVE_BASE_M)))
        if reach > REACH_M:
            raise FrankaError(
                f"unreachable: ({target.x:.3f}, {target.y:.3f}, {target.z:.3f}) puts the wrist "
                f"{reach:.3f} m from the shoulder, beyond the arm's {REACH_M} m"
            )

        def azimuth(p: Any) -> float:
            return math.atan2(p.y - base[1], p.x - base[0])

        d = geometry.wrap_angle(target.theta - here.theta)
        shift = geometry.wrap_angle(azimuth(target) - azimuth(here))
        turns = sorted((d, d - 2 * math.pi, d + 2 * math.pi), key=abs)
        fits = [t for t in turns if abs(q7 - t + shift) <= WRIST_LIMIT_RAD]
        if not fits:
            return_q7 = [round(q7 - t + shift, 2) for t in turns]
            raise FrankaError(
                f"unreachable: yaw {target.theta:.2f} rad needs the last joint at "
                f"{return_q7[0]} rad (or {return_q7[1:]}), outside +-{WRIST_LIMIT_RAD:.2f} rad"
            )
        turn = fits[0]
        parts = max(1, math.ceil(abs(turn) / MAX_TURN_PER_MOTION_RAD))
        out = []
        for k in range(1, parts + 1):
            f = k / parts
            out.append(
                geometry.Pose4(
                    here.x + f * (target.x - here.x),
                    here.y + f * (target.y - here.y),
                    here.z + f * (target.z - here.z),
                    geometry.wrap_angle(here.theta + f * turn),
                )
            )
        out[-1] = target
        return out

    def move_by(self, displacement_ee: Any) -> Any:
        checked = _core.validate_pose4(displacement_ee, "move_by: displacement")
        if not checked.ok:
            return checked
        try:
            start = self.ee_pose()
        except FrankaError as exc:
            return _failure(str(exc))
        return self.move_to(geometry.apply_displacement(start, displacement_ee))

    def apply_twist(self, twist_ee: Any, dt: float) -> Any:
        v = np.asarray(twist_ee.v, dtype=float)
        w = np.asarray(twist_ee.w, dtype=float)
        if not (np.all(np.isfinite(v)) and np.all(np.isfinite(w))):
            return _failure("apply_twist: twist: expected finite numbers")
        if not (math.isfinite(dt) and dt > 0):
            return _failure(f"apply_twist: dt: expected a finite duration > 0 s, got {dt}")
        refused = self._refuse("apply_twist")
        if refused is not None:
            return refused
        c, robot = self.config, self._robot
        speed, spin = float(np.linalg.norm(v)), float(np.linalg.norm(w))
        scale = min(
            1.0,
            c.max_linear_speed / speed if speed else 1.0,
            c.max_angular_speed / spin if spin else 1.0,
        )
        executed = geometry.Twist(v * scale, w * scale)
        self._stop_requested.clear()
        try:
            t0 = self.now()
            # Part of a stream while the last twist's motion runs (its overlap not yet over).
            streaming = self._velocity_active and (
                t0 <= self._twist_until + 1e-3 or bool(robot.is_in_control)
            )
            start: np.ndarray | None = None
            if not streaming and speed == 0.0 and spin == 0.0:
                # Holding still outside a stream (collection's settle after a move): the arm
                # holds its pose between motions, so no velocity motion is needed, nor the
                # stream entry's servo (up to stream_entry_timeout_s more, which a served
                # ApplyTwist's deadline of dt + 1 s wall does not leave on a slow simulator).
                self._drain()
                while self.now() < t0 + dt - 5e-4:
                    if self._stop_requested.is_set():
                        return _failure("stopped: apply_twist interrupted by stop()")
                    time.sleep(0.0005)
                return _core.MoveResult.success()
            if not streaming:  # the first twist of a stream: the last motion must have ended
                self._drain()
                if self._pose_mode:
                    start = self._enter_velocity_mode()
                t0 = self.now()
            self._recover()
            T_OE = self._T_OW @ self.pose_matrix()
            # The stream's reference: the exact integral of the twists so far, from where the
            # stream started. Velocities alone drift (franky-sim's Cartesian velocity motions
            # travel a few % short or long); the feedback term pulls the hand back onto the
            # integral, so the replay follows the commanded trajectory.
            if streaming and self._twist_ref is not None:
                ref = self._twist_ref
            else:
                ref = start if start is not None else T_OE
            v_O = ref[:3, :3] @ executed.v
            w_O = ref[:3, :3] @ executed.w
            k = c.twist_feedback_gain
            e_p, e_w = self._pose_error(ref, T_OE)
            v_O = v_O + np.clip(k * e_p, -c.twist_feedback_max_m_s, c.twist_feedback_max_m_s)
            w_O = w_O + np.clip(k * e_w, -c.twist_feedback_max_rad_s, c.twist_feedback_max_rad_s)
            self._twist_ref = geometry.integrate_twist(ref, executed, dt)
            motion = self._velocity(v_O, w_O, T_OE, int(round((dt + c.twist_overlap_s) * 1000)))
            robot.move(motion, asynchronous=True)
            self._velocity_active = True
            self._twist_until = t0 + dt + c.twist_overlap_s
            while self.now() < t0 + dt - 5e-4:
                if self._stop_requested.is_set():
                    return _failure("stopped: apply_twist interrupted by stop()")
                robot.poll_motion()  # raises what the motion raised (a reflex, the network)
                time.sleep(0.0005)
        except FrankaError as exc:
            return _failure(str(exc))
        except Exception as exc:
            self._velocity_active = False
            return self._map_exception(exc, "apply_twist")
        result = _core.MoveResult.success()
        if scale < 1.0:
            result.executed_twist = executed
        return result

    def set_gripper(self, command: float) -> None:
        if not self.config.has_gripper:
            raise FrankaError("set_gripper: this arm has no gripper (FrankaConfig.has_gripper)")
        if not math.isfinite(command):
            raise ValueError(f"set_gripper: command: expected a number in [0, 1], got {command}")
        self._require()
        c = max(0.0, min(1.0, float(command)))
        width = (1.0 - c) * self._max_width
        cfg, f = self.config, self._franky
        self._finish_gripper()
        self._gripper_cmd = c
        try:
            if c > cfg.grasp_above:
                # A grasp holds its force on whatever it closes on; the 1 m epsilons accept any
                # width (a tight outer bound fails on fingers that settle a hair past fully
                # open), so an object of any size, or none, ends the command without an error.
                self._gripper.grasp(width, cfg.gripper_speed, cfg.gripper_force, 1.0, 1.0)
            else:
                self._gripper.move(width, cfg.gripper_speed)
        except f.NetworkException as exc:
            raise FrankaError(f"connection lost: {self._lose(exc, 'set_gripper')}") from exc
        except (f.GripperException, f.CommandException) as exc:
            raise FrankaError(
                f"set_gripper({command}): libfranka {type(exc).__name__}: {exc}"
            ) from exc

    def _finish_gripper(self) -> None:
        """Waits for hand_follow's asynchronous gripper command (libfranka's gripper runs one
        command at a time)."""
        future, self._gripper_future = self._gripper_future, None
        if future is None:
            return
        try:
            future.get()
        except Exception as exc:  # a failed grasp: the next command is what counts
            log.warning("franka: asynchronous gripper command: %s: %s", type(exc).__name__, exc)

    def gripper_command(self) -> float:
        """The gripper's opening as a command (0 open .. 1 closed)."""
        if self._gripper is None:
            return 0.0
        width = float(self._gripper.width)
        return max(0.0, min(1.0, 1.0 - width / self._max_width))

    def gripper_state(self) -> Any:
        """What the Franka Hand holds: closed by command and stopped apart by something.

        libfranka's ``is_grasped`` is not used: set_gripper grasps with 1 m epsilons (any width
        ends the command without an error), under which is_grasped is true whatever the fingers
        closed on, nothing included."""
        if self._gripper is None:
            return _core.GripperState()  # unknown: no gripper, or not connected
        self._finish_gripper()
        try:
            width = max(0.0, float(self._gripper.width))
        except self._franky.NetworkException as exc:
            raise FrankaError(f"connection lost: {self._lose(exc, 'gripper_state')}") from exc
        closed = (self._gripper_cmd or 0.0) > self.config.grasp_above
        holding = closed and width > HOLDING_MIN_WIDTH_M
        return _core.GripperState(known=True, holding=holding, width_m=width)

    def stop(self) -> None:
        self._stop_requested.set()
        self._velocity_active = False
        robot = self._robot
        if robot is None:
            return
        try:
            robot.stop()
        except Exception as exc:  # never throws: the safety path
            log.warning("franka stop(): %s: %s", type(exc).__name__, exc)

    # -- teach mode --------------------------------------------------------------------------
    def set_teach_mode(self, on: bool) -> None:
        """On a real arm: libfranka's guiding mode with x, y, z and yaw free (the person
        presses the enabling buttons on the Pilot grip to move it). Motions are refused while
        it is on."""
        robot = self._require()
        if on and not self._teach:
            self.stop()
            try:
                robot.join_motion(timeout=1.0)
            except Exception as exc:  # the motion stop() ended reports its preemption
                log.info("franka: set_teach_mode: %s: %s", type(exc).__name__, exc)
        try:
            self._set_guiding(robot, bool(on))
        except self._franky.NetworkException as exc:
            raise FrankaError(f"connection lost: {self._lose(exc, 'set_teach_mode')}") from exc
        self._teach = bool(on)
        self._stop_requested.clear()

    def _set_guiding(self, robot: Any, on: bool) -> None:
        # x, y, z and yaw free: rarbot's poses are 4-DoF. elbow: free while guiding.
        robot.set_guiding_mode([True, True, True, False, False, True], on)

    def teach_mode(self) -> bool:
        return self._teach

    def read_teach(self) -> Any:
        """Pose (full SE(3) T_WE), gripper command, robot time; ``button`` is the driver's
        ``press_button()`` latch (libfranka exposes no Pilot button state)."""
        pressed, self._button = getattr(self, "_button", False), False
        gripper = self._gripper_cmd if self._gripper_cmd is not None else self.gripper_command()
        return _core.TeachSample(self.pose_matrix(), gripper, self.now(), pressed)

    def press_button(self) -> None:
        """Latches a confirm / stop press for the next read_teach (a script's "button")."""
        self._button = True


class FrankaSimDriver(FrankaDriver):
    """The driver on the ``rarbot robot franka-sim`` scene: its camera, plus episode control
    (reset: open, back to the start pose, object placed from the seed; judge: the scene's
    grasp check) and the scripted hand of teach mode (``hand_follow``)."""

    def _set_guiding(self, robot: Any, on: bool) -> None:
        # franky-sim has no guiding-mode command (it drops the connection on one): its "hand"
        # is hand_follow, which moves the arm through franky like any motion.
        return None

    def _scene(self) -> Any:
        if not hasattr(self.camera, "request"):
            raise FrankaError("franka-sim: the camera is not the franka-sim scene's (--camera sim)")
        return self.camera

    def _reconnect(self) -> None:
        """Episode control and the scripted hand are the scene's: a client may call them
        between two sessions (after one client's Disconnect, before the next's Connect), so
        they connect the arm first when it is not."""
        if self._robot is None:
            self.connect()

    def reset_episode(self, seed: int) -> None:
        scene = self._scene()
        self._reconnect()
        if self._teach:
            self.set_teach_mode(False)
        self.set_gripper(0.0)
        start = geometry.Pose4(*scene.scene_info["start_pose"])
        result = self.move_to(start)
        if not result.ok:
            raise FrankaError(f"reset_episode({seed}): back to the start pose: {result.reason}")
        scene.request({"op": "reset", "seed": int(seed)}, timeout_s=120.0)

    def judge_episode(self, settle: bool = True, settle_s: float = 2.5) -> Any:
        reply, _ = self._scene().request(
            {"op": "judge", "settle": bool(settle), "settle_s": float(settle_s)},
            timeout_s=120.0 + 10.0 * float(settle_s),
        )
        return _core.TaskOutcome(
            success=bool(reply["success"]),
            progress=float(reply["progress"]),
            detail=str(reply["detail"]),
            object=str(reply["object"]),
            split=str(reply["split"]),
            task=str(reply["task"]),
        )

    def hand_follow(self, pose: Any, gripper: float, dt: float) -> None:
        """The scripted person's hand: in teach mode, carries the arm to `pose` (4x4 T_WE,
        world) through franky (an asynchronous Cartesian motion, preempted by the next
        call), starts the gripper when its command changed (asynchronously: the hand goes on
        while the fingers close, as a person's would) and returns after dt of robot time."""
        if not self._teach:
            raise FrankaError("hand_follow: teach mode is off (set_teach_mode(True) first)")
        robot, f = self._require(), self._franky
        T_WE = np.asarray(pose, dtype=float)
        if T_WE.shape != (4, 4) or not np.all(np.isfinite(T_WE)):
            raise ValueError(f"hand_follow: pose: expected a finite (4, 4) T_WE, got {T_WE.shape}")
        commanded = self._gripper_cmd if self._gripper_cmd is not None else self.gripper_command()
        if abs(gripper - commanded) > 0.2:
            self._start_gripper(gripper)
        t0 = self.now()
        self._recover()
        motion = f.CartesianMotion(
            f.RobotPose(f.Affine(self._T_OW @ T_WE @ self._E_T_TCP)),
            f.ReferenceType.Absolute,
            self._factor(self.config.dynamics_factor * 2),
        )
        self._pose_mode = True  # a twist stream after it must enter velocity control first
        try:
            robot.move(motion, asynchronous=True)
            while self.now() < t0 + dt:
                robot.poll_motion()
                time.sleep(0.0005)
        except f.NetworkException as exc:
            raise FrankaError(f"connection lost: {self._lose(exc, 'hand_follow')}") from exc

    def _start_gripper(self, command: float) -> None:
        c = max(0.0, min(1.0, float(command)))
        cfg, f = self.config, self._franky
        self._finish_gripper()
        self._gripper_cmd = c
        try:
            if c > cfg.grasp_above:  # as set_gripper: a grasp holding its force, any width
                self._gripper_future = self._gripper.grasp_async(
                    (1.0 - c) * self._max_width, cfg.gripper_speed, cfg.gripper_force, 1.0, 1.0
                )
            else:
                self._gripper_future = self._gripper.move_async(
                    (1.0 - c) * self._max_width, cfg.gripper_speed
                )
        except f.NetworkException as exc:
            raise FrankaError(f"connection lost: {self._lose(exc, 'hand_follow')}") from exc

    def gripper_busy(self) -> bool:
        """hand_follow's gripper command is still running."""
        future = self._gripper_future
        return future is not None and not future.wait(0.0)

    def scripted_hand(
        self,
        phase: str,
        realtime_factor: float = 1.0,
        *,
        lock: Any = None,
        should_stop: Callable[[], bool] | None = None,
        on_step: Callable[[], None] | None = None,
        dt: float = 0.05,
    ) -> tuple[bool, str, int, float]:
        """Plays the person's hand for the scene's grasp (``hand.py``: phase "bottleneck" or
        "demonstrate") through hand_follow, in teach mode. Returns (ok, reason, steps, robot
        seconds), like the simulator's ``play_hand``. realtime_factor: 1 a person's pace in
        robot time, f > 1 f times faster, 0 as fast as the arm follows. `lock` is held per step
        only, so ReadTeach polls in between; while the fingers close the hand waits (a person
        lifts once the grasp holds)."""
        from rarbot.robots.franka import hand

        if phase not in hand.HAND_PHASES:
            raise ValueError(
                f"scripted_hand: phase: expected one of {hand.HAND_PHASES}, got {phase!r}"
            )
        if not (math.isfinite(realtime_factor) and realtime_factor >= 0):
            raise ValueError(
                f"scripted_hand: realtime_factor: expected >= 0, got {realtime_factor}"
            )
        guard = lock if lock is not None else contextlib.nullcontext()
        scene = self._scene()
        info = scene.scene_info
        if "grasp" not in info or "bottleneck_in_object" not in info:
            return (
                False,
                "the franka-sim scene predates the scripted hand (its info lacks grasp and "
                "bottleneck_in_object): restart `rarbot robot franka-sim`",
                0,
                0.0,
            )
        with guard:
            self._reconnect()
            if not self._teach:
                return False, "scripted_hand: teach mode is off (SetTeachMode(true) first)", 0, 0.0
            state, _ = scene.request({"op": "state"})
            x, y, z = state["object_position"]
            obj = geometry.Pose4(x, y, z, float(state.get("object_yaw", 0.0)))
            start = self.pose_matrix()
            t_start = self.now()
        plan = hand.hand_plan(phase, start, obj, info["bottleneck_in_object"], info["grasp"])
        poses, gripper = hand.sample_plan(start, plan, dt)
        wait = dt / realtime_factor if realtime_factor > 0 else dt / 10.0
        steps, previous = 0, None
        try:
            for i, (T, g) in enumerate(zip(poses, gripper, strict=True)):
                if should_stop is not None and should_stop():
                    return False, f"hand stopped after {i} of {len(poses)} steps", steps, 0.0
                # The fingers still closing: hold the last pose until the grasp holds.
                while previous is not None and self.gripper_busy():
                    with guard:
                        self.hand_follow(previous, g, wait)
                    time.sleep(0.002)
                with guard:
                    self.hand_follow(T, g, wait)
                previous = T
                steps += 1
                if on_step is not None:
                    on_step()
                # The reader waits on the same lock and must get its turn.
                time.sleep(0.002)
            while self.gripper_busy():
                with guard:
                    self.hand_follow(previous, gripper[-1], wait)
        except (FrankaError, ValueError) as exc:
            return False, f"hand step {steps}: {exc}", steps, 0.0
        except Exception as exc:  # a libfranka reflex in the motion: named, never raised
            return (
                False,
                f"hand step {steps}: {self._map_exception(exc, 'hand_follow').reason}",
                steps,
                0.0,
            )
        with guard:
            seconds = self.now() - t_start
        return True, "", steps, seconds


def make_franka_driver(config: FrankaConfig, camera: Any = None) -> FrankaDriver:
    """FrankaSimDriver (episode control, scripted hand) on the franka-sim camera, else the
    plain FrankaDriver. Not connected yet."""
    from rarbot.robots.franka.cameras import SimWristCamera

    if isinstance(camera, SimWristCamera):
        return FrankaSimDriver(config, camera)
    return FrankaDriver(config, camera)
