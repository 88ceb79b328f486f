"""Control-loop figures of the Franka driver on the simulated FR3 (franky-sim), loopback only.

    python -m rarbot.robots.franka.bench [--object can_train_0] [--json out.json]

Starts `rarbot robot franka-sim` on a random 127.x.y.z, measures, kills it:
- the simulator's speed (robot time / wall time) on this machine;
- ``observe()`` in the driver (a render in the scene process, over its loopback socket) and
  over gRPC (``rarbot robot serve --driver franka``, rarbot's C++ client);
- a servo step through the bridge (observe + a 1 mm ``move_by``);
- ``move_to`` accuracy over 8 targets;
- a 2 s replay at 100 Hz (a smooth demonstration-like twist sequence) in the driver: the
  tracking error against the integral of the commanded twists, sampled after every twist;
  and the same sequence through the bridge (``StreamTwists``): its end error;
- ``stop()``: from the call to the move's return, and how far the hand went after it."""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import random
import signal
import subprocess
import sys
import threading
import time
from typing import Any

import numpy as np

READY = "rarbot robot franka-sim: robot "


def _cpu() -> str:
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


class _Child:
    def __init__(self, cmd: list[str], ready: str, timeout_s: float = 120.0) -> None:
        self.proc = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1
        )
        deadline, seen = time.monotonic() + timeout_s, []
        self.line = ""
        while time.monotonic() < deadline:
            line = self.proc.stdout.readline()
            if not line:
                break
            seen.append(line)
            if ready in line:
                self.line = line
                break
        if not self.line:
            self.stop()
            raise RuntimeError(f"{cmd[3:5]} did not start: {''.join(seen)[-1500:]}")
        threading.Thread(target=lambda: [None for _ in self.proc.stdout], daemon=True).start()

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=15)


def _pct(values: list[float]) -> dict[str, float]:
    a = np.asarray(values, dtype=float)
    return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)), "n": len(a)}


def demo_twists(n: int, dt: float) -> list[Any]:
    """A smooth twist sequence that starts and ends at rest (a demonstration's shape)."""
    from rarbot import geometry

    out = []
    for k in range(n):
        s = k / (n - 1)
        ramp = math.sin(math.pi * s) ** 2  # 0 at both ends
        out.append(
            geometry.Twist(
                v=(0.06 * ramp * math.cos(2 * math.pi * s), 0.05 * ramp, -0.04 * ramp),
                w=(0.0, 0.0, 0.5 * ramp),
            )
        )
    return out


def run(object_name: str) -> dict[str, Any]:
    from rarbot import _core, geometry
    from rarbot.robots import connect
    from rarbot.robots.franka.cameras import SimWristCamera
    from rarbot.robots.franka.driver import FrankaConfig, make_franka_driver

    rng = random.Random(os.getpid())
    host = f"127.{rng.randint(1, 254)}.{rng.randint(0, 255)}.{rng.randint(1, 254)}"
    py = [sys.executable, "-m", "rarbot.cli", "robot"]
    scene = _Child(
        py
        + ["franka-sim", "--object", object_name, "--hostname", host, "--camera-port", "0"]
        + ["--placements", "4"],
        READY,
    )
    out: dict[str, Any] = {"cpu": _cpu(), "cores": os.cpu_count(), "object": object_name}
    try:
        camera_address = scene.line.split("camera ")[1].split(",")[0]
        d = make_franka_driver(
            FrankaConfig(robot_ip=host, dynamics_factor=0.5), SimWristCamera(camera_address)
        )
        d.connect()
        start = _core.Pose4(*d.camera.scene_info["start_pose"])
        assert d.move_to(start).ok

        t0, w0 = d.now(), time.monotonic()
        time.sleep(2.0)
        out["sim_speed_robot_s_per_wall_s"] = (d.now() - t0) / (time.monotonic() - w0)

        lat = []
        for _ in range(20):
            t = time.perf_counter()
            d.observe()
            lat.append((time.perf_counter() - t) * 1000)
        out["observe_in_driver_ms"] = _pct(lat)

        errors = []
        for k in range(8):
            a = 2 * math.pi * k / 8
            target = _core.Pose4(
                0.12 * math.cos(a), 0.12 * math.sin(a), 0.25 + 0.05 * k, 0.3 * a - 1
            )
            assert d.move_to(target).ok
            errors.append(float(np.linalg.norm(d.ee_pose().translation() - target.translation())))
        out["move_to_error_mm"] = {"max": 1000 * max(errors), "mean": 1000 * float(np.mean(errors))}

        dt, n = 0.01, 200
        twists = demo_twists(n, dt)
        assert d.move_to(_core.Pose4(0.0, 0.0, 0.45, 0.0)).ok
        T = d.pose_matrix()
        track, t_first = [], 0.0
        for k, tw in enumerate(twists):
            t = time.perf_counter()
            r = d.apply_twist(tw, dt)
            if k == 0:
                t_first = time.perf_counter() - t
            assert r.ok, r.reason
            T = geometry.integrate_twist(T, tw, dt)
            track.append(float(np.linalg.norm(d.pose_matrix()[:3, 3] - T[:3, 3])))
        time.sleep(0.3)
        end = float(np.linalg.norm(d.pose_matrix()[:3, 3] - T[:3, 3]))
        out["replay_in_driver_mm"] = {
            "max": 1000 * max(track),
            "rms": 1000 * float(np.sqrt(np.mean(np.square(track)))),
            "end": 1000 * end,
            "first_twist_wall_s": t_first,
        }

        # stop(): a long move interrupted after 0.4 s.
        assert d.move_to(start).ok
        res: dict[str, Any] = {}
        th = threading.Thread(
            target=lambda: res.setdefault("r", d.move_to(_core.Pose4(-0.2, -0.2, 0.15, 0.0)))
        )
        th.start()
        time.sleep(0.4)
        t = time.perf_counter()
        p_stop = d.ee_pose().translation()
        d.stop()
        th.join()
        back = time.perf_counter() - t
        time.sleep(0.5)
        out["stop"] = {
            "return_ms": 1000 * back,
            "travel_after_mm": 1000 * float(np.linalg.norm(d.ee_pose().translation() - p_stop)),
            "reason": res["r"].reason,
        }
        assert d.move_to(start).ok
        d.disconnect()

        server = _Child(
            py
            + ["serve", "--driver", "franka", "--robot-ip", host, "--camera", "sim"]
            + ["--camera-address", camera_address, "--address", "127.0.0.1:0"],
            "listening on",
        )
        try:
            address = server.line.split("listening on ")[1].split(" ")[0]
            options = _core.GrpcRobotOptions()
            # franky-sim runs below real time on a small machine (sim_speed above), and the
            # client's stream deadline is n dt + this margin in wall time.
            options.twist_margin_s = 30.0
            robot = connect(f"grpc://{address}", options)
            lat, servo = [], []
            for _ in range(20):
                t = time.perf_counter()
                robot.observe()
                lat.append((time.perf_counter() - t) * 1000)
            for k in range(10):
                t = time.perf_counter()
                robot.observe()
                r = robot.move_by(_core.Pose4(0.001 * (1 if k % 2 else -1), 0.0, 0.0, 0.0))
                servo.append((time.perf_counter() - t) * 1000)
                assert r.ok, r.reason
            out["observe_over_grpc_ms"] = _pct(lat)
            out["servo_step_over_grpc_ms"] = _pct(servo)
            assert robot.move_to(_core.Pose4(0.0, 0.0, 0.45, 0.0)).ok
            # The driver's pose after the stream, through the bridge (4-DoF: the twists keep
            # the hand pointing down, so the 4-DoF integral is the full one).
            T0 = geometry.end_effector_to_se3(robot.ee_pose())
            Tn = T0
            for tw in twists:
                Tn = geometry.integrate_twist(Tn, tw, dt)
            t = time.perf_counter()
            result, sent = robot.stream_twists(twists, dt)
            wall = time.perf_counter() - t
            assert result.ok, result.reason
            time.sleep(0.3)
            p = robot.ee_pose()
            out["replay_over_grpc"] = {
                "end_error_mm": 1000 * float(np.linalg.norm(p.translation() - Tn[:3, 3])),
                "yaw_error_rad": float(
                    geometry.wrap_angle(p.theta - geometry.end_effector_from_se3(Tn).theta)
                ),
                "twists": sent,
                "wall_s": wall,
            }
            del robot
        finally:
            server.stop()
    finally:
        scene.stop()
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--object", default="can_train_0")
    p.add_argument("--json", default=None, help="also write the figures here")
    args = p.parse_args(argv)
    figures = run(args.object)
    text = json.dumps(figures, indent=1)
    print(text)
    if args.json:
        with open(args.json, "w") as f:
            f.write(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
