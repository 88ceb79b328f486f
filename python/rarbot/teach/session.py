"""Kinesthetic teaching (the paper's Sec. III-A) on any robot with teach mode.

The person (1) guides the arm to the bottleneck pose and confirms: the bottleneck observation,
pose and camera model are kept; (2) demonstrates the task from there while the recorder reads
the arm at ``rate_hz``, until the person confirms again (Enter or the driver's button); (3)
checks the result: the readings become end-effector twists (rarbot.teach.trajectory), their
integral must lie within 1 mm and 0.5 degrees of the readings, and a picture shows the path
and the profiles; (4) keeps it or teaches again. Only a kept demonstration touches the memory,
in one atomic append, so an interruption at any moment leaves the memory as it was.

The taught demonstration holds one observation (the bottleneck itself, label zero): the memory
format needs at least one, and ``rarbot collect`` replaces it by the autonomous observations.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from rarbot import _core
from rarbot import constants as C
from rarbot.teach.trajectory import (
    Fidelity,
    TaughtTrajectory,
    TeachRecording,
    fidelity,
    tilt_from_down,
    trajectory_from_recording,
)

SPLITS = ("train", "intra", "inter")
ATTRS_TAUGHT = "taught"  # attributes_json: how the demonstration was taught
ATTRS_CAMERA = "camera_model"  # attributes_json: the driver's camera model at teaching
ATTRS_COLLECTION = "collection"  # attributes_json: how the observations were collected


class TeachError(RuntimeError):
    """Teaching cannot go on (no teach mode, a tilted bottleneck, a name taken...)."""


class TeachAborted(TeachError):
    """The person quit; the memory is unchanged."""


@dataclass(frozen=True)
class TeachConfig:
    name: str  # the object's name in the memory (object_id); `collect --demo` refers to it
    task: str  # e.g. grasp, pour, unscrew
    object_class: str = ""  # default: the name
    split: str = "train"
    rate_hz: float = C.CONTROL_RATE_HZ  # reading rate and the replay's step rate
    max_seconds: float = 300.0  # a demonstration longer than this stops recording
    tilt_tolerance_deg: float = 5.0  # the bottleneck's hand must point down within this
    position_tolerance_m: float = 0.001  # fidelity of the twists' integral to the readings
    rotation_tolerance_deg: float = 0.5
    stop_after_button: bool = True  # the driver's button ends the demonstration too
    max_speed: float = 1.0  # m/s between readings, when the driver states no speed limit
    # The object's rotational symmetry about its vertical axis (1 none, n n-fold, 0 continuous;
    # alignment training treats symmetric views as equivalent) and where that axis is (world
    # x, y); None: under the camera's optical centre at the bottleneck, where a person centres
    # the object in view.
    rotational_symmetry: int = 1
    axis_xy: tuple[float, float] | None = None

    def validate(self) -> TeachConfig:
        if not self.name or any(c in self.name for c in "/\\\n"):
            raise ValueError(
                f"teach: name: expected a non-empty name without '/', got {self.name!r}"
            )
        if not self.task:
            raise ValueError("teach: task: expected a task name (e.g. grasp, pour, unscrew)")
        if self.split not in SPLITS:
            raise ValueError(f"teach: split: expected one of {SPLITS}, got {self.split!r}")
        if not (0 < self.rate_hz <= 1000):
            raise ValueError(f"teach: rate_hz: expected in (0, 1000], got {self.rate_hz}")
        if not self.max_seconds > 0:
            raise ValueError(f"teach: max_seconds: expected > 0, got {self.max_seconds}")
        if not (isinstance(self.rotational_symmetry, int) and self.rotational_symmetry >= 0):
            raise ValueError(
                "teach: rotational_symmetry: expected 1 (none), n >= 2 (n-fold) or 0 "
                f"(continuous), got {self.rotational_symmetry!r}"
            )
        return self


@dataclass
class Taught:
    """One attempt: what will be stored if the person keeps it."""

    bottleneck_pose: Any  # _core.Pose4
    bottleneck: Any  # _core.RgbdImage
    camera: Any  # _core.CameraModel or None
    recording: TeachRecording
    trajectory: TaughtTrajectory
    fidelity: Fidelity
    tilt_rad: float
    driver: str
    # The gripper as the robot sensed it at the bottleneck (_core.GripperState): what retrieval
    # by robot state compares the live state with.
    gripper: Any = None
    plot: Path | None = None
    problems: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems

    def summary(self) -> str:
        r = self.recording
        lines = [
            f"{len(r)} readings over {r.duration:.2f} s (largest gap {r.largest_gap() * 1000:.0f} ms) "
            f"-> {len(self.trajectory)} steps of {self.trajectory.dt * 1000:.0f} ms",
            f"replay vs readings: {self.fidelity}",
            f"gripper: {int(np.count_nonzero(np.diff(self.trajectory.gripper) != 0))} changes, "
            f"ends at {self.trajectory.gripper[-1]:.2f}",
        ]
        if self.plot:
            lines.append(f"picture: {self.plot}")
        lines += [f"PROBLEM: {p}" for p in self.problems]
        return "\n".join(lines)


class Person(Protocol):
    """Who teaches: a person at a terminal, or a script playing one (tests, the simulator)."""

    def say(self, text: str) -> None: ...

    # Returns once the arm is at the bottleneck.
    def at_bottleneck(self) -> None: ...

    # Returns at once; sets `done` when the demonstration is over.
    def start_demonstration(self, done: threading.Event) -> None: ...

    # "keep", "redo" or "quit".
    def review(self, taught: Taught) -> str: ...


class TerminalPerson:
    """Prompts on stdout, answers by Enter on stdin, or by the arm's own button when the
    driver has one (`button`: reads it, e.g. ``lambda: robot.read_teach().button``)."""

    def __init__(
        self, read_line: Callable[[str], str] = input, button: Callable[[], bool] | None = None
    ) -> None:
        self._read = read_line
        self._button = button

    def say(self, text: str) -> None:
        print(text, flush=True)

    def _enter_or_button(self, prompt: str, done: threading.Event | None = None) -> None:
        """Returns (or sets `done`) on Enter, or on the button when there is one."""
        pressed = done or threading.Event()

        def wait() -> None:
            try:
                self._read(prompt)
            except EOFError:
                pass
            pressed.set()

        threading.Thread(target=wait, name="rarbot-teach-enter", daemon=True).start()
        if done is not None:
            return
        while not pressed.wait(0.05):
            if self._button is not None and self._button():
                print("(button)", flush=True)
                return

    def at_bottleneck(self) -> None:
        self._enter_or_button(
            "Guide the arm to the bottleneck pose (gripper pointing down, the object in view), "
            "then press Enter" + (" or the arm's button" if self._button else "") + ": "
        )

    def start_demonstration(self, done: threading.Event) -> None:
        # The recorder itself stops on the driver's button (its readings carry it).
        print("Recording: demonstrate the task now; press Enter when done.", flush=True)
        self._enter_or_button("", done)

    def review(self, taught: Taught) -> str:
        print(taught.summary(), flush=True)
        choices = "[r]edo / [q]uit" if not taught.ok else "[k]eep / [r]edo / [q]uit"
        while True:
            answer = self._read(f"Keep this demonstration? {choices}: ").strip().lower()
            if answer in ("k", "keep") and taught.ok:
                return "keep"
            if answer in ("r", "redo"):
                return "redo"
            if answer in ("q", "quit"):
                return "quit"


class ScriptedPerson:
    """A script in the person's place: `hand(phase)` moves the arm in teach mode (the
    simulator's scripted hand, in process or over SimControl.Hand) and blocks until done."""

    def __init__(
        self,
        hand: Callable[[str], Any],
        tail_s: float = 0.3,
        log=print,
        attempts: int = 3,
        reset: Callable[[], None] | None = None,
    ) -> None:
        """reset: puts the scene back before teaching again (the simulator's reset to the
        taught placement); without it a bad attempt is not retried."""
        self._hand = hand
        self._reset = reset
        if reset is None:
            attempts = 1
        self._tail = tail_s
        self._log = log
        self._attempts = attempts
        self.hand_results: list[Any] = []
        self.reviewed: list[Taught] = []  # every attempt, kept or not

    def say(self, text: str) -> None:
        self._log(text)

    def at_bottleneck(self) -> None:
        if self.reviewed and self._reset is not None:
            self._reset()  # teaching again: the object back where it was
        self.hand_results.append(self._hand("bottleneck"))

    def start_demonstration(self, done: threading.Event) -> None:
        def run() -> None:
            try:
                self.hand_results.append(self._hand("demonstrate"))
                time.sleep(self._tail)  # the recorder sees the hand at rest at the end
            finally:
                done.set()

        threading.Thread(target=run, name="rarbot-scripted-hand", daemon=True).start()

    def review(self, taught: Taught) -> str:
        """Keeps a good attempt; like a person, teaches again after a bad one (the hand goes
        back to the bottleneck), up to `attempts` in all."""
        self.reviewed.append(taught)
        self._log(taught.summary())
        if taught.ok:
            return "keep"
        return "redo" if len(self.reviewed) < self._attempts else "quit"


def require_teach_mode(robot: Any) -> Any:
    info = robot.info()
    if not robot.has_teach_control():
        raise TeachError(
            f"driver '{info.driver}' has no teach mode (its Info lacks the capability "
            f"'teach_mode', capabilities: {list(info.capabilities)}); teach on a driver that "
            "lets a person guide the arm (rarbot robot serve --driver sim or franka)"
        )
    return info


def record(
    robot: Any, rate_hz: float, done: threading.Event, max_seconds: float, stop_on_button: bool
) -> TeachRecording:
    """Reads the arm at rate_hz until `done`, the button or max_seconds."""
    period = 1.0 / rate_hz
    times, poses, grip = [], [], []
    buttons = 0
    start = time.monotonic()
    next_read = start
    while True:
        s = robot.read_teach()
        times.append(s.robot_time_s)
        poses.append(np.asarray(s.pose, dtype=np.float64))
        grip.append(s.gripper)
        if s.button:
            buttons += 1
            if stop_on_button and len(times) > 1:
                break
        if done.is_set() or time.monotonic() - start > max_seconds:
            break
        next_read += period
        delay = next_read - time.monotonic()
        if delay > 0:
            done.wait(delay)
        else:
            next_read = time.monotonic()  # behind: read again now, do not burst
    # A robot clock that did not move between readings (a simulator whose hand paused) gives
    # repeated readings: keep the first of each time.
    t = np.asarray(times, dtype=np.float64)
    keep = np.concatenate([[True], np.diff(t) > 0])
    return TeachRecording(t[keep], np.stack(poses)[keep], np.asarray(grip)[keep], buttons)


def teach_once(robot: Any, config: TeachConfig, person: Person) -> Taught:
    """One attempt: bottleneck, demonstration, checks. Teach mode is off again on return."""
    info = require_teach_mode(robot)
    robot.set_teach_mode(True)
    try:
        person.at_bottleneck()
        at_b = robot.read_teach()
        pose_b = np.asarray(at_b.pose, dtype=np.float64)
        tilt = tilt_from_down(pose_b)
        if math.degrees(tilt) > config.tilt_tolerance_deg:
            raise TeachError(
                f"the hand is tilted {math.degrees(tilt):.1f} deg from pointing down at the "
                f"bottleneck (tolerance {config.tilt_tolerance_deg} deg): a bottleneck is a "
                "gripper-down pose; straighten the hand and teach again"
            )
        bottleneck = robot.observe()
        _core.check_observation(bottleneck, f"the bottleneck observation of '{info.driver}'")
        gripper = robot.gripper_state()
        done = threading.Event()
        person.start_demonstration(done)
        recording = record(
            robot, config.rate_hz, done, config.max_seconds, config.stop_after_button
        )
    finally:
        robot.set_teach_mode(False)
    trajectory = trajectory_from_recording(recording, 1.0 / config.rate_hz)
    fid = fidelity(recording, trajectory)
    taught = Taught(
        bottleneck_pose=_core.end_effector_from_se3(pose_b),
        bottleneck=bottleneck,
        camera=info.camera,
        recording=recording,
        trajectory=trajectory,
        fidelity=fid,
        tilt_rad=tilt,
        driver=info.driver,
        gripper=gripper,
    )
    if not fid.within(config.position_tolerance_m, math.radians(config.rotation_tolerance_deg)):
        taught.problems.append(
            f"the replay's integral is {fid} away from the readings (tolerance "
            f"{config.position_tolerance_m * 1000:.1f} mm, {config.rotation_tolerance_deg} deg): "
            "readings were lost or the arm jumped; teach again"
        )
    speed = float(np.linalg.norm(trajectory.twists[:, :3], axis=1).max())
    limit = info.max_linear_speed if info.max_linear_speed > 0 else config.max_speed
    if speed > limit:
        taught.problems.append(
            f"the hand moved at {speed:.2f} m/s between two readings, above {limit:.2f} m/s "
            "(the driver's limit, or max_speed): a jump or lost readings; teach again"
        )
    if recording.largest_gap() > 5.0 / config.rate_hz:
        taught.problems.append(
            f"the readings have a gap of {recording.largest_gap():.2f} s (rate {config.rate_hz} "
            "Hz): the driver answered too slowly; teach again"
        )
    return taught


def taught_demonstration(taught: Taught, config: TeachConfig) -> Any:
    """The rarbot.buffer.Demonstration of a kept attempt (one observation: the bottleneck)."""
    from rarbot.buffer import Demonstration

    b = taught.bottleneck_pose
    rgb = np.array(taught.bottleneck.rgb, dtype=np.uint8, copy=True)
    depth = np.array(taught.bottleneck.depth, dtype=np.float32, copy=True)
    pose = np.array([b.x, b.y, b.z, b.theta], dtype=np.float64)
    attrs: dict[str, Any] = {
        ATTRS_TAUGHT: {
            "driver": taught.driver,
            "rate_hz": config.rate_hz,
            "readings": len(taught.recording),
            "seconds": taught.recording.duration,
            "fidelity_mm": taught.fidelity.max_position_m * 1000,
            "fidelity_deg": math.degrees(taught.fidelity.max_rotation_rad),
            "bottleneck_tilt_deg": math.degrees(taught.tilt_rad),
            "taught_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        },
        ATTRS_COLLECTION: "none yet (the bottleneck observation only; run rarbot collect)",
    }
    g = taught.gripper
    if g is not None and g.known:
        attrs[C.ATTRS_START_HOLDING] = bool(g.holding)
        if math.isfinite(g.width_m):
            attrs[C.ATTRS_START_GRIPPER_WIDTH] = float(g.width_m)
    cam = taught.camera
    if config.rotational_symmetry != 1:
        if config.axis_xy is not None:
            axis = [float(config.axis_xy[0]), float(config.axis_xy[1])]
        else:
            offset = [cam.offset_x_m, cam.offset_y_m, 0.0] if cam is not None else [0.0, 0.0, 0.0]
            centre = np.asarray(_core.yaw_frame_to_se3(b)) @ np.array([*offset, 1.0])
            axis = [float(centre[0]), float(centre[1])]
        attrs[C.ATTRS_ROTATIONAL_SYMMETRY] = config.rotational_symmetry
        attrs[C.ATTRS_PLACEMENT] = [axis[0], axis[1], 0.0]  # the axis; its yaw is not needed
    if cam is not None:
        attrs[ATTRS_CAMERA] = {
            k: getattr(cam, k)
            for k in ("height", "width", "fx", "fy", "cx", "cy", "offset_x_m", "offset_y_m")
        }
        attrs[C.ATTRS_WRIST_CAMERA_IN_YAW_FRAME] = [cam.offset_x_m, cam.offset_y_m, 0.0]
    return Demonstration(
        object_id=config.name,
        object_class=config.object_class or config.name,
        task=config.task,
        split=config.split,
        bottleneck_pose=pose,
        bottleneck_rgb=rgb,
        bottleneck_depth=depth,
        obs_rgb=rgb[None].copy(),
        obs_depth=depth[None].copy(),
        obs_pose=pose[None].copy(),
        obs_label=np.zeros((1, 4)),
        traj_twist=np.ascontiguousarray(taught.trajectory.twists, dtype=np.float64),
        traj_gripper=np.ascontiguousarray(taught.trajectory.gripper, dtype=np.float64),
        dt=taught.trajectory.dt,
        attributes=attrs,
    ).validate()


def open_memory(memory_dir: str | Path) -> Any:
    """The memory at `memory_dir` (created when missing), the C++ buffer."""
    path = Path(memory_dir)
    if (path / C.MANIFEST_NAME).exists():
        return _core.MemoryBuffer.open(path)
    return _core.MemoryBuffer.create(path)


def find_demo(buffer: Any, name: str) -> str | None:
    """The buffer's demo name for `name` (a demo name like demo_00003, or an object_id)."""
    entries = buffer.entries
    if any(e["name"] == name for e in entries):
        return name
    hits = [e["name"] for e in entries if e["object_id"] == name]
    if len(hits) > 1:
        raise TeachError(
            f"{buffer.path}: {len(hits)} demonstrations of object '{name}' ({hits}); "
            "name one of them"
        )
    return hits[0] if hits else None


def teach(
    robot: Any,
    memory_dir: str | Path,
    config: TeachConfig,
    person: Person,
    plot_path: str | Path | None = None,
    replace: bool = False,
) -> tuple[str, Taught]:
    """Teaches until the person keeps an attempt; appends it. Returns (demo name, attempt)."""
    config.validate()
    require_teach_mode(robot)
    buffer = open_memory(memory_dir)
    existing = find_demo(buffer, config.name)
    if existing and not replace:
        raise TeachError(
            f"{memory_dir}: '{config.name}' is taught already ({existing}); choose another "
            "--name, or --replace to teach it again"
        )
    while True:
        taught = teach_once(robot, config, person)
        if plot_path is not None:
            from rarbot.teach.plot import plot_taught

            taught.plot = plot_taught(
                taught.recording, taught.trajectory, plot_path, f"{config.name} ({config.task})"
            )
        choice = person.review(taught)
        if choice == "keep":
            if not taught.ok:
                raise TeachError("teach: an attempt with problems cannot be kept")
            demo = taught_demonstration(taught, config)
            name = buffer.replace(existing, demo) if existing else buffer.append(demo)
            return name, taught
        if choice == "quit":
            raise TeachAborted("teach: quit; the memory is unchanged")
        person.say("Teaching again.")


def taught_summary(taught: Taught) -> dict:
    """JSON-ready figures of an attempt (for --json and the docs' measurements)."""
    return {
        "readings": len(taught.recording),
        "seconds": taught.recording.duration,
        "steps": len(taught.trajectory),
        "dt": taught.trajectory.dt,
        "fidelity": asdict(taught.fidelity),
        "tilt_deg": math.degrees(taught.tilt_rad),
        "problems": list(taught.problems),
        "plot": str(taught.plot) if taught.plot else None,
    }
