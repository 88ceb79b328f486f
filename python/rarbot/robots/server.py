"""Serves any ``rarbot._core.Robot`` (a Python subclass or a bound C++ robot such as
``_core.SimRobot``) as the gRPC service ``rarbot.robot.v1.Robot`` (proto/rarbot/robot/v1/
robot.proto), plus ``SimControl`` when the driver has episode control (a simulator).

    server = serve(driver, "127.0.0.1:50051")   # started; server.port is the bound port
    ...
    server.stop()                               # refuses new calls, stops the arm

Threading: driver calls are serialised by one lock, except ``Stop`` and ``Heartbeat``, which
never wait for it: ``Stop`` calls ``driver.stop()`` at once, which must interrupt a running
blocking move (``SimRobot.stop()`` may be called from any thread; a Python driver's ``stop``
must be thread-safe too). Calls that need the lock are admitted only while at least two
worker threads stay free, so a queue of waiting calls can never starve ``Stop``.

Dead-man: while the arm moves (a motion call in flight, or the last command was a twist with
no position move or stop since), a call of any method, ``Heartbeat`` included, must arrive at
least every ``deadman_ms``; otherwise the server calls ``driver.stop()`` and logs
"dead-man: no call for N ms, arm stopped" (logger ``rarbot.robots.server``). A client whose
motion call is cancelled or whose connection drops mid-motion also gets the arm stopped at
once. A client therefore heartbeats while it waits on a long blocking move."""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable, Iterator
from concurrent import futures
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, TypeVar

import grpc
import numpy as np

from rarbot.robots.proto import robot_pb2 as pb
from rarbot.robots.proto import robot_pb2_grpc as pb_grpc
from rarbot.robots.protocol import PROTOCOL_MAJOR, PROTOCOL_MINOR

LOGGER_NAME = "rarbot.robots.server"
DEFAULT_ADDRESS = "127.0.0.1:50051"
DEFAULT_DEADMAN_MS = 200
DEFAULT_MAX_MESSAGE_BYTES = 64 * 1024 * 1024  # a 1280x720 RGB-D frame is 6.4 MiB
_RESERVED_WORKERS = 2  # worker threads kept free for Stop and Heartbeat

T = TypeVar("T")


def _version() -> pb.ProtocolVersion:
    return pb.ProtocolVersion(major=PROTOCOL_MAJOR, minor=PROTOCOL_MINOR)


@dataclass(frozen=True)
class StopEvent:
    """One ``driver.stop()`` the server made: when (``time.monotonic()`` just before the call),
    why ("deadman", "cancelled", "stop_call", "error", "shutdown") and in which method."""

    time: float
    reason: str
    method: str


class _BadRequest(Exception):
    """A request the server refuses before any driver call (INVALID_ARGUMENT)."""


class _Unsupported(Exception):
    """The driver lacks the capability the call needs (FAILED_PRECONDITION)."""


class _Busy(Exception):
    """No worker thread may wait for the driver now (RESOURCE_EXHAUSTED)."""


def _finite(value: float, field: str) -> float:
    if not math.isfinite(value):
        raise _BadRequest(f"{field}: expected a finite number, got {value}")
    return value


def _pose_from(request: Any, field: str, core: Any) -> Any:
    if not request.HasField(field):
        raise _BadRequest(f"{field}: missing (expected a Pose4)")
    p = getattr(request, field)
    for name in ("x", "y", "z", "theta"):
        _finite(getattr(p, name), f"{field}.{name}")
    return core.Pose4(p.x, p.y, p.z, p.theta)


def _twist_from(request: Any, core: Any, where: str = "") -> tuple[Any, float]:
    if not request.HasField("twist_ee"):
        raise _BadRequest(f"{where}twist_ee: missing (expected a Twist)")
    t = request.twist_ee
    for name in ("vx", "vy", "vz", "wx", "wy", "wz"):
        _finite(getattr(t, name), f"{where}twist_ee.{name}")
    dt = request.dt
    if not (math.isfinite(dt) and dt > 0):
        raise _BadRequest(f"{where}dt: expected a finite duration > 0 s, got {dt}")
    return core.Twist(v=(t.vx, t.vy, t.vz), w=(t.wx, t.wy, t.wz)), dt


def _pose_msg(pose: Any) -> pb.Pose4:
    return pb.Pose4(x=pose.x, y=pose.y, z=pose.z, theta=pose.theta)


def _vec3_msg(xyz: Any) -> pb.Vec3:
    x, y, z = xyz
    return pb.Vec3(x=x, y=y, z=z)


def _move_result_msg(result: Any) -> pb.MoveResult:
    out = pb.MoveResult(ok=bool(result.ok), reason=str(result.reason))
    if result.executed_pose is not None:
        out.executed_pose.CopyFrom(_pose_msg(result.executed_pose))
    if result.executed_twist is not None:
        v, w = (
            np.asarray(a, dtype=np.float64)
            for a in (result.executed_twist.v, result.executed_twist.w)
        )
        out.executed_twist.CopyFrom(pb.Twist(vx=v[0], vy=v[1], vz=v[2], wx=w[0], wy=w[1], wz=w[2]))
    return out


def _image_bytes(image: Any) -> tuple[int, int, bytes, bytes]:
    """(height, width, rgb HWC uint8 bytes, depth float32 little-endian bytes) of an RgbdImage;
    a driver's inconsistent image is an error naming what is wrong."""
    rgb = np.asarray(image.rgb)
    depth = np.asarray(image.depth)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ValueError(f"rgb: expected uint8 (H, W, 3), got {rgb.dtype} {rgb.shape}")
    if depth.shape != rgb.shape[:2] or depth.dtype.kind != "f":
        raise ValueError(
            f"depth: expected float (H, W) = {rgb.shape[:2]} (the rgb's size), "
            f"got {depth.dtype} {depth.shape}"
        )
    depth_le = np.ascontiguousarray(depth, dtype="<f4")
    return rgb.shape[0], rgb.shape[1], np.ascontiguousarray(rgb).tobytes(), depth_le.tobytes()


def _split_address(address: str) -> tuple[str, str]:
    host, sep, port = address.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise ValueError(
            f"serve: address: expected HOST:PORT (e.g. {DEFAULT_ADDRESS}), got {address!r}"
        )
    return host, port


class RobotServer:
    """A started gRPC server around one driver; see the module docstring. Build it with
    ``serve()``. A context manager: leaving the block stops the server and the arm."""

    def __init__(
        self,
        driver: Any,
        address: str = DEFAULT_ADDRESS,
        deadman_ms: int = DEFAULT_DEADMAN_MS,
        max_workers: int = 8,
        max_message_bytes: int = DEFAULT_MAX_MESSAGE_BYTES,
        log: logging.Logger | None = None,
    ) -> None:
        from rarbot import _core

        if _core is None or not isinstance(driver, _core.Robot):
            raise TypeError(
                f"serve: driver: expected a rarbot._core.Robot (a subclass or a bound robot such "
                f"as SimRobot), got {type(driver).__name__}"
            )
        if not (isinstance(deadman_ms, int) and deadman_ms > 0):
            raise ValueError(f"serve: deadman_ms: expected an integer > 0, got {deadman_ms!r}")
        if max_workers < _RESERVED_WORKERS + 1:
            raise ValueError(
                f"serve: max_workers: expected >= {_RESERVED_WORKERS + 1} ({_RESERVED_WORKERS} stay "
                f"free for Stop and Heartbeat), got {max_workers}"
            )
        if max_message_bytes <= 0:
            raise ValueError(f"serve: max_message_bytes: expected > 0, got {max_message_bytes}")
        host, _ = _split_address(address)
        self._core = _core
        self.driver = driver
        self.deadman_ms = deadman_ms
        self.max_message_bytes = max_message_bytes
        self.log = log or logging.getLogger(LOGGER_NAME)
        self.episode_control = bool(driver.has_episode_control())

        self._driver_lock = threading.Lock()
        self._admission = threading.BoundedSemaphore(max_workers - _RESERVED_WORKERS)
        # Dead-man state, guarded by _state_lock.
        self._state_lock = threading.Lock()
        self._last_call = time.monotonic()
        self._motions_in_flight = 0
        self._twist_latched = False
        self._tripped_for_call: float | None = None  # last_call whose silence tripped already
        self._last_trip = 0.0
        self._stops: list[StopEvent] = []

        self._grpc = grpc.server(
            futures.ThreadPoolExecutor(max_workers=max_workers, thread_name_prefix="rarbot-rpc"),
            options=[
                ("grpc.max_send_message_length", max_message_bytes),
                ("grpc.max_receive_message_length", max_message_bytes),
                ("grpc.so_reuseport", 0),  # a taken port is an error, not a shared one
            ],
        )
        pb_grpc.add_RobotServicer_to_server(_RobotServicer(self), self._grpc)
        if self.episode_control:
            pb_grpc.add_SimControlServicer_to_server(_SimControlServicer(self), self._grpc)
        try:
            port = self._grpc.add_insecure_port(address)
        except RuntimeError as exc:
            raise OSError(f"serve: cannot listen on {address}: {exc}") from exc
        if port == 0:
            raise OSError(f"serve: cannot listen on {address} (port taken or host not local?)")
        self.port = port
        self.address = f"{host}:{port}"
        self._closing = threading.Event()
        self._stopped = False
        self._grpc.start()
        self._deadman = threading.Thread(
            target=self._deadman_loop, name="rarbot-deadman", daemon=True
        )
        self._deadman.start()
        self.log.info(
            "serving %s on %s (dead-man %d ms, SimControl %s)",
            type(driver).__name__,
            self.address,
            deadman_ms,
            "on" if self.episode_control else "off",
        )

    # --- state a test or a caller may read --------------------------------------------------
    @property
    def stops(self) -> list[StopEvent]:
        """Every driver.stop() the server made, oldest first."""
        with self._state_lock:
            return list(self._stops)

    @property
    def last_deadman_stop(self) -> float | None:
        """time.monotonic() of the dead-man's latest driver.stop(), or None."""
        times = [s.time for s in self.stops if s.reason == "deadman"]
        return times[-1] if times else None

    @property
    def last_call(self) -> float:
        """time.monotonic() when the latest call (or streamed message) arrived."""
        with self._state_lock:
            return self._last_call

    @property
    def moving(self) -> bool:
        """The dead-man's view: a motion call in flight or a twist latched."""
        with self._state_lock:
            return self._motions_in_flight > 0 or self._twist_latched

    # --- life cycle --------------------------------------------------------------------------
    def stop(self, grace: float | None = 1.0) -> None:
        """Refuses new calls, stops the arm (ending a running move), waits up to `grace` s for
        calls in flight, then ends the dead-man. Idempotent."""
        if self._stopped:
            return
        self._stopped = True
        done = self._grpc.stop(grace)
        self._stop_arm("shutdown", "RobotServer.stop")
        done.wait()
        self._closing.set()
        self._deadman.join()
        self.log.info("stopped serving on %s", self.address)

    def wait_for_termination(self, timeout: float | None = None) -> bool:
        return self._grpc.wait_for_termination(timeout)

    def __enter__(self) -> RobotServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # --- internals ---------------------------------------------------------------------------
    def _touch(self) -> None:
        with self._state_lock:
            self._last_call = time.monotonic()

    def _set_latched(self, latched: bool) -> None:
        with self._state_lock:
            self._twist_latched = latched

    def _stop_arm(self, reason: str, method: str) -> StopEvent:
        event = StopEvent(time.monotonic(), reason, method)
        with self._state_lock:
            self._stops.append(event)
            self._twist_latched = False
        try:
            self.driver.stop()
        except Exception:  # the safety path goes on; a bound driver's stop() never raises
            self.log.exception("driver.stop() raised (%s, in %s)", reason, method)
        return event

    def _deadman_loop(self) -> None:
        limit = self.deadman_ms / 1000.0
        period = min(0.005, limit / 10)  # the reaction is at most limit + period (+ stop())
        while not self._closing.wait(period):
            now = time.monotonic()
            with self._state_lock:
                moving = self._motions_in_flight > 0 or self._twist_latched
                last_call = self._last_call
                silence = now - last_call
                first = self._tripped_for_call != last_call
                again = not first and now - self._last_trip >= limit
                if not (moving and silence >= limit and (first or again)):
                    continue
                self._tripped_for_call = last_call
                self._last_trip = now
            self._stop_arm("deadman", "dead-man")
            if first:
                self.log.warning(
                    "dead-man: no call for %d ms, arm stopped (limit %d ms)",
                    round(silence * 1000),
                    self.deadman_ms,
                )
            else:  # a move still in flight after the dead-man's stop: stop again
                self.log.warning(
                    "dead-man: the arm still moves %d ms after a stop; stopping again",
                    round(silence * 1000),
                )

    @contextmanager
    def _admitted(self) -> Iterator[None]:
        if not self._admission.acquire(blocking=False):
            raise _Busy("server busy: every worker thread that may wait for the driver is taken")
        try:
            yield
        finally:
            self._admission.release()

    @contextmanager
    def _motion(self, context: grpc.ServicerContext, method: str) -> Iterator[None]:
        """Marks a motion in flight for the dead-man and stops the arm if the client cancels
        or disconnects before the call ends."""
        finished = threading.Event()

        def on_rpc_done() -> None:
            if not finished.is_set():
                self.log.warning("%s: the client went away mid-motion; arm stopped", method)
                self._stop_arm("cancelled", method)

        if not context.add_callback(on_rpc_done):  # already terminated: do not start moving
            raise _Busy("the call was cancelled before the motion started")
        with self._state_lock:
            self._motions_in_flight += 1
        try:
            yield
        except BaseException:
            self._stop_arm(
                "error", method
            )  # a motion that failed abnormally: never leave it moving
            raise
        finally:
            finished.set()
            with self._state_lock:
                self._motions_in_flight -= 1

    def _run(self, context: grpc.ServicerContext, method: str, body: Callable[[], T]) -> T:
        """Runs `body` (which takes the driver lock itself) mapping errors to gRPC statuses that
        name the method."""
        self._touch()
        status: tuple[grpc.StatusCode, str] | None = None
        try:
            with self._admitted():
                return body()
        except _BadRequest as exc:
            status = (grpc.StatusCode.INVALID_ARGUMENT, f"{method}: {exc}")
        except _Busy as exc:
            status = (grpc.StatusCode.RESOURCE_EXHAUSTED, f"{method}: {exc}")
        except _Unsupported as exc:
            status = (grpc.StatusCode.FAILED_PRECONDITION, f"{method}: {exc}")
        except grpc.RpcError:  # a client stream that broke off (StreamTwists): nobody to tell
            status = (grpc.StatusCode.CANCELLED, f"{method}: the client's stream broke off")
        except Exception as exc:
            self.log.warning("%s: the driver raised %s: %s", method, type(exc).__name__, exc)
            status = (
                grpc.StatusCode.INTERNAL,
                f"{method}: the driver raised {type(exc).__name__}: {exc}",
            )
        context.abort(*status)
        raise AssertionError("unreachable: context.abort raises")

    @contextmanager
    def _driver(self) -> Iterator[Any]:
        with self._driver_lock:
            yield self.driver


class _RobotServicer(pb_grpc.RobotServicer):
    def __init__(self, server: RobotServer) -> None:
        self.s = server
        self.core = server._core

    def Info(self, request, context):
        def body():
            with self.s._driver() as d:
                info = d.info()
            reply = pb.InfoReply(
                version=_version(),
                driver=info.driver,
                image_height=info.image_height,
                image_width=info.image_width,
                depth_unit_m=info.depth_unit_m,
                max_linear_speed=info.max_linear_speed,
                max_angular_speed=info.max_angular_speed,
                max_linear_accel=info.max_linear_accel,
                max_yaw_turn=info.max_yaw_turn,
                capabilities=list(info.capabilities),
                deadman_ms=self.s.deadman_ms,
            )
            if info.camera is not None:
                c = info.camera
                reply.camera.CopyFrom(
                    pb.CameraModel(
                        height=c.height,
                        width=c.width,
                        fx=c.fx,
                        fy=c.fy,
                        cx=c.cx,
                        cy=c.cy,
                        offset_x_m=c.offset_x_m,
                        offset_y_m=c.offset_y_m,
                    )
                )
            if info.workspace_min is not None and info.workspace_max is not None:
                reply.workspace_min.CopyFrom(_vec3_msg(info.workspace_min))
                reply.workspace_max.CopyFrom(_vec3_msg(info.workspace_max))
            return reply

        return self.s._run(context, "Info", body)

    def Connect(self, request, context):
        def body():
            with self.s._driver() as d:
                d.connect()
            return pb.StatusReply(version=_version())

        return self.s._run(context, "Connect", body)

    def Disconnect(self, request, context):
        def body():
            with self.s._driver() as d:
                d.disconnect()
            return pb.StatusReply(version=_version())

        return self.s._run(context, "Disconnect", body)

    def Observe(self, request, context):
        def body():
            # The time and pose right after the capture, under the same lock: no command of
            # this server runs between them.
            with self.s._driver() as d:
                image = d.observe()
                robot_time = d.now()
                pose = d.ee_pose()
            height, width, rgb, depth = _image_bytes(image)
            return pb.ObserveReply(
                version=_version(),
                height=height,
                width=width,
                rgb=rgb,
                depth=depth,
                robot_time_s=robot_time,
                pose_at_capture=_pose_msg(pose),
            )

        return self.s._run(context, "Observe", body)

    def EePose(self, request, context):
        def body():
            with self.s._driver() as d:
                pose = d.ee_pose()
            return pb.PoseReply(version=_version(), pose=_pose_msg(pose))

        return self.s._run(context, "EePose", body)

    def Now(self, request, context):
        def body():
            with self.s._driver() as d:
                t = d.now()
            return pb.NowReply(version=_version(), robot_time_s=t)

        return self.s._run(context, "Now", body)

    def _move(self, context, method: str, command: Callable[[Any], Any], twist: bool):
        with self.s._motion(context, method), self.s._driver() as d:
            result = command(d)
        # A position move ends at rest; a velocity command may keep a real arm moving until
        # the next command, so the dead-man watches it until then.
        self.s._set_latched(twist)
        return pb.MoveReply(version=_version(), result=_move_result_msg(result))

    def MoveTo(self, request, context):
        def body():
            target = _pose_from(request, "target_world", self.core)
            return self._move(context, "MoveTo", lambda d: d.move_to(target), twist=False)

        return self.s._run(context, "MoveTo", body)

    def MoveBy(self, request, context):
        def body():
            displacement = _pose_from(request, "displacement_ee", self.core)
            return self._move(context, "MoveBy", lambda d: d.move_by(displacement), twist=False)

        return self.s._run(context, "MoveBy", body)

    def ApplyTwist(self, request, context):
        def body():
            twist, dt = _twist_from(request, self.core)
            return self._move(context, "ApplyTwist", lambda d: d.apply_twist(twist, dt), twist=True)

        return self.s._run(context, "ApplyTwist", body)

    def StreamTwists(self, request_iterator, context):
        def body():
            applied = 0
            failure = last = None
            with self.s._motion(context, "StreamTwists"):
                for request in request_iterator:
                    self.s._touch()  # each streamed twist counts as a call for the dead-man
                    twist, dt = _twist_from(request, self.core, where=f"twist {applied}: ")
                    with self.s._driver() as d:
                        result = d.apply_twist(twist, dt)
                    self.s._set_latched(True)
                    if not result.ok:
                        failure = result  # the replay ends at its first failure
                        break
                    applied += 1
                    last = result
            if failure is not None:
                out = _move_result_msg(failure)
            elif applied:
                out = _move_result_msg(last)
            else:
                out = pb.MoveResult(ok=True)
            return pb.StreamTwistsReply(version=_version(), result=out, applied=applied)

        return self.s._run(context, "StreamTwists", body)

    def SetGripper(self, request, context):
        def body():
            command = _finite(request.command, "command")
            if not 0.0 <= command <= 1.0:
                raise _BadRequest(f"command: expected in [0, 1] (0 open, 1 closed), got {command}")
            # The fingers move until set_gripper returns: a motion for the dead-man.
            with self.s._motion(context, "SetGripper"), self.s._driver() as d:
                d.set_gripper(command)
            return pb.StatusReply(version=_version())

        return self.s._run(context, "SetGripper", body)

    def Stop(self, request, context):
        # Never waits for the driver lock: it must interrupt the move that holds it.
        self.s._touch()
        self.s._stop_arm("stop_call", "Stop")
        return pb.StatusReply(version=_version())

    def Heartbeat(self, request, context):
        self.s._touch()
        return pb.StatusReply(version=_version())

    def _teach_driver(self, d: Any) -> Any:
        if not d.has_teach_control():
            raise _Unsupported(
                f"driver {type(d).__name__} has no teach mode (capability 'teach_mode')"
            )
        return d

    def SetTeachMode(self, request, context):
        def body():
            with self.s._driver() as d:
                self._teach_driver(d).set_teach_mode(bool(request.on))
            self.s._set_latched(False)  # the person moves the arm now, not a twist
            return pb.StatusReply(version=_version())

        return self.s._run(context, "SetTeachMode", body)

    def ReadTeach(self, request, context):
        def body():
            with self.s._driver() as d:
                sample = self._teach_driver(d).read_teach()
            pose = np.asarray(sample.pose, dtype=np.float64)
            qw, qx, qy, qz = _quaternion(pose[:3, :3])
            return pb.TeachReply(
                version=_version(),
                pose_world=pb.Transform(
                    x=pose[0, 3], y=pose[1, 3], z=pose[2, 3], qw=qw, qx=qx, qy=qy, qz=qz
                ),
                gripper=sample.gripper,
                robot_time_s=sample.robot_time_s,
                button=bool(sample.button),
            )

        return self.s._run(context, "ReadTeach", body)

    def GripperState(self, request, context):
        def body():
            with self.s._driver() as d:
                state = d.gripper_state()
            if not state.known:
                raise _Unsupported(
                    f"driver {type(d).__name__} cannot sense its gripper "
                    "(capability 'gripper_state')"
                )
            return pb.GripperStateReply(
                version=_version(), holding=bool(state.holding), width_m=float(state.width_m)
            )

        return self.s._run(context, "GripperState", body)


class _SimControlServicer(pb_grpc.SimControlServicer):
    def __init__(self, server: RobotServer) -> None:
        self.s = server

    def Reset(self, request, context):
        def body():
            with self.s._driver() as d:
                d.reset_episode(request.seed)
            self.s._set_latched(False)  # the arm is back at its start pose, at rest
            return pb.StatusReply(version=_version())

        return self.s._run(context, "Reset", body)

    def TaskOutcome(self, request, context):
        def body():
            settle_s = _finite(request.settle_s, "settle_s")
            if settle_s < 0:
                raise _BadRequest(f"settle_s: expected >= 0 s, got {settle_s}")
            with self.s._driver() as d:
                outcome = d.judge_episode(request.settle, settle_s)
            return pb.TaskOutcomeReply(
                version=_version(),
                success=bool(outcome.success),
                progress=outcome.progress,
                detail=outcome.detail,
                object=outcome.object,
                split=outcome.split,
                task=outcome.task,
            )

        return self.s._run(context, "TaskOutcome", body)

    def Hand(self, request, context):
        def body():
            from rarbot.robots.sim_hand import HAND_PHASES, play_hand

            if request.phase not in HAND_PHASES:
                raise _BadRequest(f"phase: expected one of {HAND_PHASES}, got {request.phase!r}")
            factor = _finite(request.realtime_factor, "realtime_factor") or 1.0
            if factor < 0:
                raise _BadRequest(f"realtime_factor: expected > 0 (or 0: 1), got {factor}")
            scripted = getattr(self.s.driver, "scripted_hand", None)  # the FR3 scene's
            if scripted is not None:
                self.s._touch()
                ok, reason, steps, seconds = scripted(
                    request.phase,
                    factor,
                    lock=self.s._driver_lock,
                    should_stop=lambda: self.s._stopped,
                    on_step=self.s._touch,
                )
                result = pb.MoveResult(ok=bool(ok), reason=str(reason))
                return pb.HandReply(version=_version(), result=result, steps=steps, seconds=seconds)
            if not hasattr(self.s.driver, "hand_step"):
                raise _Unsupported("this driver has no scripted hand (only the simulators have)")
            self.s._touch()
            # One driver-lock acquisition per hand step: ReadTeach polls get in between.
            result = play_hand(
                self.s.driver,
                request.phase,
                lock=self.s._driver_lock,
                realtime_factor=factor,
                should_stop=lambda: self.s._stopped,
                on_step=self.s._touch,
            )
            return pb.HandReply(
                version=_version(),
                result=_move_result_msg(result.result),
                steps=result.steps,
                seconds=result.seconds,
            )

        return self.s._run(context, "Hand", body)


def _quaternion(R: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd: the largest of the four
    squared components first, so no division by a small number)."""
    t = np.trace(R)
    cands = [t, R[0, 0], R[1, 1], R[2, 2]]
    k = int(np.argmax(cands))
    if k == 0:
        w = math.sqrt(max(1.0 + t, 0.0)) / 2
        q = (
            w,
            (R[2, 1] - R[1, 2]) / (4 * w),
            (R[0, 2] - R[2, 0]) / (4 * w),
            (R[1, 0] - R[0, 1]) / (4 * w),
        )
    else:
        i = k - 1
        j, m = (i + 1) % 3, (i + 2) % 3
        v = [0.0, 0.0, 0.0]
        v[i] = math.sqrt(max(1.0 + R[i, i] - R[j, j] - R[m, m], 0.0)) / 2
        v[j] = (R[j, i] + R[i, j]) / (4 * v[i])
        v[m] = (R[m, i] + R[i, m]) / (4 * v[i])
        w = (R[m, j] - R[j, m]) / (4 * v[i])
        q = (w, v[0], v[1], v[2])
    n = math.sqrt(sum(c * c for c in q))
    sign = -1.0 if q[0] < 0 else 1.0
    return tuple(sign * c / n for c in q)  # type: ignore[return-value]


def serve(
    driver: Any,
    address: str = DEFAULT_ADDRESS,
    deadman_ms: int = DEFAULT_DEADMAN_MS,
    max_workers: int = 8,
    log: logging.Logger | None = None,
    max_message_bytes: int = DEFAULT_MAX_MESSAGE_BYTES,
) -> RobotServer:
    """Serves `driver` on `address` (HOST:PORT; port 0 picks a free one, see .port) and returns
    the started server. Binds only that address: 127.0.0.1 keeps it on this machine."""
    return RobotServer(
        driver,
        address=address,
        deadman_ms=deadman_ms,
        max_workers=max_workers,
        max_message_bytes=max_message_bytes,
        log=log,
    )
