"""The simulated FR3 scene: franky-sim's MuJoCo FR3 (the libfranka protocol on HOSTNAME, TCP
1337 and the gripper's 1338), extended before start with rarbot's table, one catalog object
and an RGB-D camera fixed to the FR3 hand; plus a small loopback server (``_ipc.py``) that
renders that camera, resets the object and judges the grasp.

    python scene_server.py --spec SCENE.json [--hostname 127.0.0.1] [--camera-port 50061]

Run by path, never imported as ``rarbot...``: this process loads franky-sim's MuJoCo (the
``mujoco`` wheel), and ``import rarbot`` would load ``rarbot._core``, which links another
MuJoCo (symbol clash). ``rarbot robot franka-sim`` writes SCENE.json in a rarbot process
(``scene_spec.py``) and then replaces itself with this script (exec).

Once both servers listen it prints one line
"rarbot robot franka-sim: robot HOSTNAME, camera 127.0.0.1:PORT, object NAME" and serves until
SIGINT / SIGTERM. Every request is answered by the simulation loop between two 1 ms physics
ticks, so an image, a reset or a verdict always sees one consistent physics state (a render
pauses the simulated clock, never tears a frame).

Frames: rarbot's world (table top z = table_height, table centred on the origin); the FR3 base
stands at ``base_in_world``. rarbot's end-effector frame E on the FR3 hand is the TCP rotated
by E_YAW_IN_TCP about z (rarbot's fingers close along x_E, the Franka Hand's along the TCP's y)
and raised by E_ABOVE_TCP_M (rarbot's E origin is the finger base, the TCP the fingertips).
The camera sits at the spec's ``camera_offset_in_e`` in E, looking along +z_E, as in rarbot's
simulator."""

from __future__ import annotations

import argparse
import json
import math
import os
import queue
import signal
import socket
import sys
import threading
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _ipc  # noqa: E402  (this file's sibling, by path: no rarbot import)

PREFIX = "rarbot robot franka-sim"
HAND_BODY = "robot0_hand"
CAMERA_NAME = "rarbot_wrist"
OBJECT_BODY = "object"
OBJECT_JOINT = "object_free"
PHYSICS_DT = 0.001  # franky-sim steps MuJoCo at 1 kHz, one step per libfranka state


def _rot_x(a: float) -> Any:
    import numpy as np

    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]], dtype=float)


def _rot_z(a: float) -> Any:
    import numpy as np

    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=float)


def camera_in_hand(offset_in_e: tuple[float, float, float]) -> tuple[Any, Any]:
    """(position (3,), rotation (3, 3)) of the MuJoCo camera in the hand body's frame: hand ->
    TCP (TCP_IN_HAND_M along z) -> E (yaw E_YAW_IN_TCP, E_ABOVE_TCP_M up) -> camera (at the
    offset, rotated by pi about x: MuJoCo cameras look along -z, the camera along +z_E)."""
    import numpy as np

    R_he = _rot_z(_ipc.E_YAW_IN_TCP)
    p_he = np.array([0.0, 0.0, _ipc.TCP_IN_HAND_M - _ipc.E_ABOVE_TCP_M])
    position = p_he + R_he @ np.asarray(offset_in_e, dtype=float)
    return position, R_he @ _rot_x(math.pi)


def _fragment(text: str, what: str) -> list[ET.Element]:
    try:
        return list(ET.fromstring(f"<fragment>{text}</fragment>"))
    except ET.ParseError as exc:
        raise ValueError(f"scene spec: {what}: not well-formed MJCF ({exc})") from exc


def _fmt(values: Any) -> str:
    return " ".join(f"{float(v):.6g}" for v in values)


def extend_scene(sim: Any, spec: dict[str, Any]) -> None:
    """Adds rarbot's table, the object and the wrist camera to franky-sim's scene tree (before
    start), moves franky-sim's ground plane down to rarbot's floor and puts the base on a
    pedestal."""
    import mujoco
    import numpy as np

    scene, worldbody = sim.scene, sim.worldbody
    th = float(spec["table_height"])
    hx, hy = float(spec["table_half_x"]), float(spec["table_half_y"])
    floor_z = th - 0.75  # as rarbot's World
    for geom in worldbody.findall("geom"):
        if geom.get("name") == "ground":
            geom.set("pos", f"0 0 {floor_z:.6g}")
    # Fixed extent and clip planes, as rarbot's World: metric depth does not depend on the scene.
    ET.SubElement(scene, "statistic", extent="2", center=f"0 0 {th:.6g}")
    visual = scene.find("visual")
    if visual is None:
        visual = ET.SubElement(scene, "visual")
    h, w = int(spec["camera_height"]), int(spec["camera_width"])
    ET.SubElement(visual, "global", offwidth=str(max(w, 640)), offheight=str(max(h, 480)))
    ET.SubElement(visual, "map", znear="0.01", zfar="5")
    # rarbot's World renders without shadows or MSAA (its notes measure shadows as the main
    # cost); franky-sim's defaults (a 4096 shadow map, 8 samples) cost ~4x per frame on CPU GL.
    for quality in visual.findall("quality"):
        quality.set("shadowsize", "1024")
        quality.set("offsamples", "0")
    for light in worldbody.findall("light"):
        light.set("castshadow", "false")
    option = scene.find("option")
    if option is not None:
        # rarbot's World grasps with elliptic cones and impratio 10: friction grasps hold.
        option.set("cone", "elliptic")
        option.set("impratio", "10")

    asset = scene.find("asset")
    ET.SubElement(
        asset,
        "texture",
        name="table_wood",
        type="2d",
        builtin="checker",
        rgb1="0.62 0.47 0.33",
        rgb2="0.58 0.43 0.30",
        mark="random",
        markrgb="0.45 0.33 0.22",
        random="0.04",
        width="256",
        height="256",
    )
    ET.SubElement(
        asset,
        "material",
        name="table_wood",
        texture="table_wood",
        texrepeat="6 6",
        texuniform="true",
        specular="0.1",
        shininess="0.2",
    )
    for element in _fragment(spec.get("mjcf_assets", ""), "mjcf_assets"):
        asset.append(element)

    table = ET.SubElement(worldbody, "body", name="table", pos=f"0 0 {th:.6g}")
    thick = 0.03
    ET.SubElement(
        table,
        "geom",
        name="table_top",
        type="box",
        size=_fmt((hx, hy, thick / 2)),
        pos=_fmt((0, 0, -thick / 2)),
        material="table_wood",
    )
    leg_h = (th - thick) - floor_z
    for i in range(4):
        sx, sy = (1 if i & 1 else -1), (1 if i & 2 else -1)
        ET.SubElement(
            table,
            "geom",
            name=f"table_leg{i}",
            type="box",
            size=_fmt((0.025, 0.025, leg_h / 2)),
            pos=_fmt((sx * (hx - 0.04), sy * (hy - 0.04), -thick - leg_h / 2)),
            rgba="0.35 0.26 0.18 1",
            contype="0",
            conaffinity="0",
        )
    bx, by, bz, _ = (float(v) for v in spec["base_in_world"])
    ET.SubElement(
        worldbody,
        "geom",
        name="pedestal",
        type="box",
        size=_fmt((0.1, 0.1, (bz - floor_z) / 2)),
        pos=_fmt((bx, by, (bz + floor_z) / 2)),
        rgba="0.25 0.25 0.27 1",
    )

    obj = ET.SubElement(worldbody, "body", name=OBJECT_BODY, pos=f"0 0 {th:.6g}")
    if spec.get("free_joint", True):
        ET.SubElement(obj, "freejoint", name=OBJECT_JOINT)
    for element in _fragment(spec["mjcf_body"], "mjcf_body"):
        obj.append(element)

    hand = next((b for b in worldbody.iter("body") if b.get("name") == HAND_BODY), None)
    if hand is None:
        raise ValueError(
            f"franky-sim's scene has no body {HAND_BODY!r} (franky-sim 1.0.x expected)"
        )
    position, rotation = camera_in_hand(tuple(spec["camera_offset_in_e"]))
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rotation).reshape(-1))
    ET.SubElement(
        hand,
        "camera",
        name=CAMERA_NAME,
        pos=_fmt(position),
        quat=_fmt(quat),
        fovy=f"{float(spec['camera_fovy_deg']):.6g}",
    )
    # The camera's housing (visual only): what a RealSense on a wrist mount looks like to the
    # other cameras; the wrist camera itself sits at its front face.
    ET.SubElement(
        hand,
        "geom",
        name="rarbot_wrist_housing",
        type="box",
        size="0.012 0.045 0.012",
        pos=_fmt(position - rotation @ np.array([0.0, 0.0, -0.013])),
        quat=_fmt(quat),
        rgba="0.1 0.1 0.1 1",
        contype="0",
        conaffinity="0",
        mass="0.001",
    )


@dataclass
class _Request:
    header: dict[str, Any]
    done: threading.Event = field(default_factory=threading.Event)
    reply: dict[str, Any] = field(default_factory=dict)
    payload: bytes = b""
    due_time: float | None = None  # simulated time at which a delayed reply is sent


class GraspMonitor:
    """Lifted >= lift_height_m above where the object rested after its reset, continuously for
    hold_time_s of simulated time."""

    def __init__(self, lift_height_m: float, hold_time_s: float) -> None:
        self.lift_height_m = lift_height_m
        self.hold_time_s = hold_time_s
        self.rest_z = 0.0
        self.lift_m = 0.0
        self.lifted_since: float | None = None
        self.longest_hold_s = 0.0

    def reset(self, rest_z: float) -> None:
        self.rest_z, self.lift_m, self.lifted_since, self.longest_hold_s = rest_z, 0.0, None, 0.0

    def update(self, t: float, z: float) -> None:
        self.lift_m = z - self.rest_z
        if self.lift_m >= self.lift_height_m:
            if self.lifted_since is None:
                self.lifted_since = t
            self.longest_hold_s = max(self.longest_hold_s, t - self.lifted_since)
        else:
            self.lifted_since = None

    def held_s(self, t: float) -> float:
        return 0.0 if self.lifted_since is None else t - self.lifted_since

    def outcome(self, t: float) -> dict[str, Any]:
        held = self.held_s(t)
        success = held >= self.hold_time_s
        lifted = max(0.0, min(1.0, self.lift_m / self.lift_height_m))
        return {
            "success": success,
            # Half for the height, half for the hold: a lift that drops early scores below one
            # that holds.
            "progress": 0.5 * lifted + 0.5 * min(1.0, held / self.hold_time_s),
            "detail": (
                f"object lifted {self.lift_m:.3f} m, held {held:.2f} s (needs >= "
                f"{self.lift_height_m:.2f} m for {self.hold_time_s:.1f} s)"
            ),
        }


class Scene:
    def __init__(self, spec: dict[str, Any], hostname: str, camera_port: int, realtime: float):
        import mujoco
        import numpy as np
        from franky_sim import DEFAULT_INITIAL_JOINT_POS, SimulationServer
        from franky_sim.mujoco_simulator import MujocoSimulator

        self.spec = spec
        self.np, self.mujoco = np, mujoco
        self.realtime = realtime
        self.sim = MujocoSimulator(enable_visualization=False)
        self.sim.init()  # what its context manager's __enter__ does
        bx, by, bz, byaw = (float(v) for v in spec["base_in_world"])
        if abs(byaw) > 1e-9:
            # franky-sim places a robot by position only.
            raise ValueError("scene spec: base_in_world: yaw must be 0 in franky-sim")
        # franky-sim's home posture with joint 7 turned by -E_YAW_IN_TCP: rarbot's yaw 0 there
        # (the flange's z points down, so a joint-7 turn is the opposite world yaw), a few cm
        # from the start pose, so the first reset is a short move.
        home = list(DEFAULT_INITIAL_JOINT_POS)
        home[6] -= _ipc.E_YAW_IN_TCP
        self.robot = self.sim.add_robot(initial_q=tuple(home), position=(bx, by, bz))
        extend_scene(self.sim, spec)
        self.server = SimulationServer(self.sim, hostname_candidates=[hostname])
        self.server.init()  # binds 1337/1338 on hostname (OSError when taken) and starts MuJoCo
        self.model, self.data = self.sim.model, self.sim.data
        self.object_body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, OBJECT_BODY)
        joint = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, OBJECT_JOINT)
        self.object_qpos = int(self.model.jnt_qposadr[joint]) if joint >= 0 else -1
        self.object_dof = int(self.model.jnt_dofadr[joint]) if joint >= 0 else -1
        self.height, self.width = int(spec["camera_height"]), int(spec["camera_width"])
        self.renderer = mujoco.Renderer(self.model, self.height, self.width)
        self.monitor = GraspMonitor(float(spec["lift_height_m"]), float(spec["hold_time_s"]))
        self.ticks = 0
        self.requests: queue.Queue[_Request] = queue.Queue()
        self.delayed: list[_Request] = []
        self.stopping = threading.Event()  # the IPC threads' signal to end
        self.stop_requested = False  # set by SIGINT / SIGTERM
        self.listener = socket.create_server(("127.0.0.1", camera_port))
        self.camera_address = f"127.0.0.1:{self.listener.getsockname()[1]}"
        self.hostname = hostname
        self.place(self.placement(0))
        self.monitor.reset(self.object_z())

    # -- physics-side helpers (simulation thread only) --------------------------------------
    @property
    def time_s(self) -> float:
        return self.ticks * PHYSICS_DT

    def object_z(self) -> float:
        return float(self.data.xpos[self.object_body][2]) if self.object_body >= 0 else 0.0

    def placement(self, seed: int) -> tuple[float, float, float]:
        placements = self.spec.get("placements") or []
        if 0 <= seed < len(placements):
            return tuple(placements[seed])  # type: ignore[return-value]
        named = (self.spec.get("seed_placements") or {}).get(str(seed))
        if named is not None:  # rarbot's World's placement of this seed, computed beforehand
            return tuple(named)  # type: ignore[return-value]
        # Past rarbot's precomputed seeds: the same ranges as rarbot's World, another stream.
        rng = self.np.random.default_rng(seed)
        return (
            float(rng.uniform(-0.10, 0.10)),
            float(rng.uniform(-0.10, 0.10)),
            float(rng.uniform(-math.pi / 2, math.pi / 2)),
        )

    def place(self, placement: tuple[float, float, float]) -> None:
        if self.object_qpos < 0:
            return
        x, y, theta = placement
        q = self.data.qpos
        a = self.object_qpos
        q[a : a + 3] = (x, y, float(self.spec["table_height"]) + 1e-4)
        q[a + 3 : a + 7] = (math.cos(theta / 2), 0.0, 0.0, math.sin(theta / 2))
        self.data.qvel[self.object_dof : self.object_dof + 6] = 0.0
        self.mujoco.mj_forward(self.model, self.data)

    def render(self) -> tuple[bytes, bytes]:
        r = self.renderer
        r.update_scene(self.data, camera=CAMERA_NAME)
        rgb = r.render()
        r.enable_depth_rendering()
        try:
            r.update_scene(self.data, camera=CAMERA_NAME)
            depth = r.render()
        finally:
            r.disable_depth_rendering()
        depth = self.np.where(self.np.isfinite(depth) & (depth > 0), depth, 0.0)
        return (
            self.np.ascontiguousarray(rgb, dtype=self.np.uint8).tobytes(),
            self.np.ascontiguousarray(depth, dtype="<f4").tobytes(),
        )

    def info(self) -> dict[str, Any]:
        s = self.spec
        keys = (
            "object_name",
            "object_task",
            "object_split",
            "camera_height",
            "camera_width",
            "camera_fovy_deg",
            "camera_offset_in_e",
            "start_pose",
            "workspace_min",
            "workspace_max",
            "base_in_world",
            "lift_height_m",
            "hold_time_s",
            "table_height",
        )
        out = {k: s[k] for k in keys}
        # The scripted hand's plan (older scene JSONs lack it: the driver then says so).
        for k in ("bottleneck_in_object", "grasp"):
            if k in s:
                out[k] = s[k]
        out.update(
            e_yaw_in_tcp=_ipc.E_YAW_IN_TCP,
            e_above_tcp_m=_ipc.E_ABOVE_TCP_M,
            robot_hostname=self.hostname,
            time_s=self.time_s,
        )
        return out

    def handle(self, req: _Request) -> bool:
        """Serves one request; False when its reply is delayed (reset, judge with settle)."""
        op = req.header.get("op")
        if op == "info":
            req.reply = self.info()
        elif op == "render":
            rgb, depth = self.render()
            req.reply = {"height": self.height, "width": self.width, "time_s": self.time_s}
            req.payload = rgb + depth
        elif op == "state":
            pos = self.data.xpos[self.object_body] if self.object_body >= 0 else [0, 0, 0]
            # rarbot's object yaw (World::ObjectPose4): the heading of the body's x axis.
            R = self.data.xmat[self.object_body].reshape(3, 3) if self.object_body >= 0 else None
            yaw = math.atan2(float(R[1, 0]), float(R[0, 0])) if R is not None else 0.0
            req.reply = {
                "time_s": self.time_s,
                "object_position": [float(v) for v in pos],
                "object_yaw": yaw,
                "lift_m": self.monitor.lift_m,
                "held_s": self.monitor.held_s(self.time_s),
            }
        elif op == "reset":
            seed = int(req.header.get("seed", 0))
            placement = self.placement(seed)
            self.place(placement)
            req.reply = {"seed": seed, "placement": list(placement)}
            req.due_time = self.time_s + float(self.spec["settle_time_s"])
            req.header["_reset"] = True
            return False
        elif op == "judge":
            settle = bool(req.header.get("settle", True))
            settle_s = float(req.header.get("settle_s", 2.5))
            if settle and settle_s > 0:
                req.due_time = self.time_s + settle_s
                return False
            req.reply = self.outcome()
        else:
            req.reply = {"error": f"op: expected info|render|state|reset|judge, got {op!r}"}
        return True

    def outcome(self) -> dict[str, Any]:
        out = self.monitor.outcome(self.time_s)
        out.update(
            object=self.spec["object_name"],
            split=self.spec["object_split"],
            task=self.spec["object_task"],
        )
        return out

    def finish_delayed(self) -> None:
        still = []
        for req in self.delayed:
            if self.time_s + 1e-9 < req.due_time:  # type: ignore[operator]
                still.append(req)
                continue
            if req.header.get("_reset"):
                self.monitor.reset(self.object_z())
                req.reply["rest_z"] = self.monitor.rest_z
            else:
                req.reply = self.outcome()
            req.done.set()
        self.delayed = still

    def run(self) -> None:
        threading.Thread(target=self._accept, name="scene-ipc", daemon=True).start()
        parent = os.getppid()
        while not self.stop_requested:
            self.server.run_once(self.realtime)
            self.ticks += 1
            # Orphaned (the test or shell that started it died without a signal): end, so a
            # crashed run never leaves a simulator holding libfranka's ports.
            if self.ticks % 500 == 0 and os.getppid() != parent:
                print(f"{PREFIX}: the parent process is gone, stopping", flush=True)
                break
            self.monitor.update(self.time_s, self.object_z())
            while True:
                try:
                    req = self.requests.get_nowait()
                except queue.Empty:
                    break
                try:
                    if self.handle(req):
                        req.done.set()
                    else:
                        self.delayed.append(req)
                except Exception as exc:  # a failed render must not end the simulation
                    req.reply = {"error": f"{type(exc).__name__}: {exc}"}
                    req.done.set()
            if self.delayed:
                self.finish_delayed()
        self.stopping.set()  # from the main thread, never from the signal handler

    # -- IPC side (one thread per connection) ------------------------------------------------
    def _accept(self) -> None:
        while not self.stopping.is_set():
            try:
                conn, _ = self.listener.accept()
            except OSError:
                return
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            threading.Thread(target=self._serve, args=(conn,), daemon=True).start()

    def _serve(self, conn: socket.socket) -> None:
        with conn:
            while not self.stopping.is_set():
                try:
                    header, _ = _ipc.recv_message(conn)
                except (OSError, _ipc.IpcError):
                    return
                req = _Request(header)
                self.requests.put(req)
                while not req.done.wait(0.2):
                    if self.stopping.is_set():
                        return
                try:
                    _ipc.send_message(conn, req.reply, req.payload)
                except OSError:
                    return

    def close(self) -> None:
        self.stopping.set()
        try:
            self.listener.close()
        except OSError:
            pass
        try:
            self.server.cleanup()
        finally:
            self.sim.cleanup()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="scene_server.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--spec", required=True, type=Path, help="SCENE.json from scene_spec.py")
    p.add_argument("--hostname", default="127.0.0.1", help="libfranka address to serve on")
    p.add_argument("--camera-port", type=int, default=50061, help="loopback port (0: any)")
    p.add_argument(
        "--realtime",
        type=float,
        default=1.0,
        help="1: pace physics at wall-clock speed (at most); 0: as fast as the CPU allows",
    )
    p.add_argument("--gl", default=os.environ.get("MUJOCO_GL", "egl"), help="MUJOCO_GL back-end")
    p.add_argument(
        "--delete-spec", action="store_true", help="remove --spec once read (a temp file)"
    )
    args = p.parse_args(argv)
    os.environ["MUJOCO_GL"] = args.gl  # read when mujoco's renderer first loads
    if "rarbot._core" in sys.modules:  # guards the one rule this process exists for
        raise SystemExit(f"{PREFIX}: rarbot._core is loaded in the scene process; it must not be")
    try:
        spec = json.loads(args.spec.read_text())
    except (OSError, ValueError) as exc:
        raise SystemExit(f"{PREFIX}: --spec {args.spec}: {exc}") from exc
    if args.delete_spec:
        args.spec.unlink(missing_ok=True)
    try:
        scene = Scene(spec, args.hostname, args.camera_port, args.realtime)
    except OSError as exc:
        raise SystemExit(
            f"{PREFIX}: cannot listen on {args.hostname} (libfranka ports 1337/1338) or "
            f"127.0.0.1:{args.camera_port} (camera): {exc}"
        ) from exc
    except ValueError as exc:
        raise SystemExit(f"{PREFIX}: {exc}") from exc

    def on_signal(signum: int, _frame: Any) -> None:
        # A plain flag: Event.set() takes a lock the interrupted main thread may hold.
        scene.stop_requested = True

    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, on_signal)
    print(
        f"{PREFIX}: robot {args.hostname}, camera {scene.camera_address}, object "
        f"{spec['object_name']}",
        flush=True,
    )
    t0 = time.monotonic()
    try:
        scene.run()
    finally:
        wall = time.monotonic() - t0
        scene.close()
    print(
        f"{PREFIX}: stopped after {scene.time_s:.1f} s simulated in {wall:.1f} s wall",
        flush=True,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
