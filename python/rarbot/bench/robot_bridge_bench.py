"""The gRPC robot bridge (rarbot.robot.v1, issue 19) on loopback, beside references measured in
the same run (the machines are shared and noisy: only same-run ratios compare):

1. Observe round trip: the C++ client `_core.GrpcRobot` against `rarbot robot serve --driver
   sim` in a child process, vs the same call in process, vs a raw loopback TCP echo (plain
   sockets, the echo server in a child process) of 64 KiB and of one 128x128 RGB-D observation.
   Then where the time goes: Observe of a pre-captured frame of the same size (a served driver
   with no camera: the bridge alone), the server's Observe handler called directly, the protobuf
   serialisation of its reply, a Now round trip of the C++ client and a Heartbeat round trip of
   the Python stub (both almost empty messages).
2. Streamed replay at 100 Hz: a driver that paces like a real arm's velocity interface
   (apply_twist returns at the next tick of a fixed 10 ms wall-clock schedule) served by
   `rarbot.robots.serve` in a child process; 300 twists through the client-streaming
   StreamTwists and 300 unary ApplyTwist calls. The driver records when each twist begins:
   achieved rate and jitter of the start intervals against 10 ms; the reference is the same
   driver called in its own process.
3. One servo step (observe + move_by of 1 mm) on the simulated arm over gRPC vs in process.

    python -m rarbot.bench.robot_bridge_bench [--quick] [--json PATH] [--out DIR]

Goals of issue 19: Observe <= 2x the raw 64 KiB echo; replay at 100 Hz with p99 jitter <= 2 ms.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
import os
import queue
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from rarbot.bench.cpu import cpu_model

OBJECT = "mug_train_0"
ECHO_64K = 64 * 1024
REPLAY_DT = 0.01
REPLAY_TWISTS = 300
SERVE_TIMEOUT_S = 90.0
OBSERVE_GOAL_X = 2.0
JITTER_GOAL_MS = 2.0
TAG = "[robot_bridge]"


def log(msg: str) -> None:
    print(f"{TAG} {msg}", flush=True)


def _percentiles_ms(seconds: list[float]) -> tuple[float, float]:
    a = 1e3 * np.asarray(seconds, dtype=np.float64)
    return float(np.percentile(a, 50)), float(np.percentile(a, 99))


def _time_calls(fn: Callable[[], Any], n: int, out: list[float]) -> None:
    for _ in range(n):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)


# --- raw TCP echo (child process) ------------------------------------------------------------
def _echo_server(conn: Any) -> None:
    """Echoes whatever one client sends until it closes: the floor of a loopback round trip."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as listener:
        listener.bind(("127.0.0.1", 0))
        listener.listen(1)
        conn.send(listener.getsockname()[1])
        client, _ = listener.accept()
        with client:
            client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            buf = bytearray(1 << 20)
            view = memoryview(buf)
            while True:
                n = client.recv_into(buf)
                if n == 0:
                    return
                client.sendall(view[:n])


class EchoClient:
    def __init__(self, port: int) -> None:
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=10)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.payload = os.urandom(1 << 20)
        self.buf = bytearray(1 << 20)

    def echo(self, n: int) -> None:
        self.sock.sendall(memoryview(self.payload)[:n])
        view, got = memoryview(self.buf), 0
        while got < n:
            k = self.sock.recv_into(view[got:n])
            if k == 0:
                raise ConnectionError("echo server closed the connection")
            got += k

    def close(self) -> None:
        self.sock.close()


# --- the paced driver (child process) --------------------------------------------------------
def _paced_driver_class():
    from rarbot import _core

    class PacedDriver(_core.Robot):
        """A velocity interface like a real arm's: apply_twist(twist, dt) returns at the first
        tick after its start of a fixed wall-clock schedule of period dt (anchored at the first
        twist of a replay), so a twist that arrives late gets less than dt and one that misses a
        tick shows as a long start interval. Records when each twist begins."""

        def __init__(self) -> None:
            super().__init__()
            self.starts: list[float] = []
            self.t0: float | None = None
            self.pose = _core.Pose4(0.4, 0.0, 0.3, 0.0)
            self.set_image(16, 16)

        def set_image(self, height: int, width: int) -> None:
            """A pre-captured frame: observe() then costs the bridge only, no camera."""
            rng = np.random.default_rng(0)
            rgb = rng.integers(0, 256, (height, width, 3), dtype=np.uint8)
            depth = rng.uniform(0.2, 0.5, (height, width)).astype(np.float32)
            self.image = _core.RgbdImage(rgb, depth)

        def reset(self) -> None:
            self.starts, self.t0 = [], None

        def apply_twist(self, twist_ee, dt):
            start = time.perf_counter()
            self.starts.append(start)
            if self.t0 is None:
                self.t0 = start
            tick = self.t0 + (math.floor((start - self.t0) / dt) + 1) * dt
            while (left := tick - time.perf_counter()) > 0:
                time.sleep(left)
            return _core.MoveResult.success()

        def observe(self):
            return self.image

        def ee_pose(self):
            return self.pose

        def move_to(self, target_world):
            self.pose = target_world
            return _core.MoveResult.success()

        def set_gripper(self, command):
            pass

        def stop(self):
            pass

        def now(self):
            return time.perf_counter()

    return PacedDriver


def _replay_server(conn: Any, deadman_ms: int) -> None:
    """Serves a PacedDriver; answers "starts" (the recorded starts, then forgets them),
    ("local", N, DT) (N twists called here, no gRPC: the pacing's own jitter), ("image", H, W)
    (observe() returns a pre-captured H x W frame) and "quit"."""
    import logging

    from rarbot import _core
    from rarbot.robots import serve
    from rarbot.robots.server import LOGGER_NAME

    # The dead-man stops the (no-op) arm 200 ms after the bench's client goes: not news here.
    logging.getLogger(LOGGER_NAME).setLevel(logging.ERROR)
    driver = _paced_driver_class()()
    with serve(driver, "127.0.0.1:0", deadman_ms=deadman_ms) as server:
        conn.send(server.address)
        while True:
            msg = conn.recv()
            if msg == "quit":
                break
            if msg == "starts":
                conn.send(list(driver.starts))
                driver.reset()
            elif msg[0] == "image":
                driver.set_image(msg[1], msg[2])
                conn.send("ok")
            elif msg[0] == "local":
                _, n, dt = msg
                driver.reset()
                twist = _core.Twist(v=(0.01, 0.0, 0.0))
                for _ in range(n):
                    driver.apply_twist(twist, dt)
                conn.send(list(driver.starts))
                driver.reset()


def _start_child(target: Callable[..., None], *args: Any, wait: bool = True) -> tuple[Any, Any]:
    """(process, parent end of its pipe). spawn, not fork: this process runs gRPC threads.
    wait: until the child's first message (its port or address) is there to read."""
    ctx = mp.get_context("spawn")
    parent, child = ctx.Pipe()
    proc = ctx.Process(target=target, args=(child, *args), daemon=True)
    proc.start()
    if wait:
        _wait_child(proc, parent)
    return proc, parent


def _wait_child(proc: Any, conn: Any) -> None:
    if not conn.poll(SERVE_TIMEOUT_S):
        proc.kill()
        raise RuntimeError(f"bench child {proc.name}: no answer within {SERVE_TIMEOUT_S} s")


def _stop_child(proc: Any, conn: Any | None) -> None:
    try:
        if conn is not None:
            conn.send("quit")
    except (OSError, BrokenPipeError):
        pass
    proc.join(10)
    if proc.is_alive():
        proc.kill()
        proc.join(5)


# --- `rarbot robot serve --driver sim` (child process) ---------------------------------------
class SimServer:
    """`rarbot robot serve --driver sim --object OBJ --address 127.0.0.1:0`; .address is parsed
    from its "listening on HOST:PORT" line. close() sends SIGTERM (it stops the arm, exits 0)."""

    def __init__(self, obj: str) -> None:
        self.stderr = tempfile.TemporaryFile(mode="w+")
        cmd = [sys.executable, "-m", "rarbot.cli", "robot", "serve", "--driver", "sim"]
        cmd += ["--object", obj, "--address", "127.0.0.1:0"]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=self.stderr, text=True)
        lines: queue.Queue[str | None] = queue.Queue()

        def pump() -> None:  # keeps the pipe drained for the server's whole life
            for line in self.proc.stdout:
                lines.put(line)
            lines.put(None)

        threading.Thread(target=pump, daemon=True).start()
        self._cmd, self._lines = cmd, lines

    def wait_ready(self) -> str:
        """The address, once the server prints that it listens."""
        cmd, lines = self._cmd, self._lines
        deadline = time.monotonic() + SERVE_TIMEOUT_S
        prefix = "rarbot robot serve: listening on "
        while True:
            try:
                line = lines.get(timeout=max(0.1, deadline - time.monotonic()))
            except queue.Empty:
                line = None
            if line is None or time.monotonic() > deadline:
                self.close()
                self.stderr.seek(0)
                raise RuntimeError(
                    f"{' '.join(cmd)}: no '{prefix}HOST:PORT' line within {SERVE_TIMEOUT_S} s; "
                    f"stderr: {self.stderr.read()[-2000:]}"
                )
            if line.startswith(prefix):
                self.address = line[len(prefix) :].split()[0]
                return self.address

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)


class _DirectContext:
    """What a servicer method needs of a grpc.ServicerContext when called in process."""

    def abort(self, code: Any, details: str) -> None:
        raise RuntimeError(f"{code}: {details}")

    def add_callback(self, callback: Callable[[], None]) -> bool:
        return True

    def is_active(self) -> bool:
        return True


# --- the three measurements ------------------------------------------------------------------
# --- the three measurements ------------------------------------------------------------------
OBSERVE_GRPC = "Observe gRPC (C++ client, sim server child)"
OBSERVE_LOCAL = "Observe in process (sim)"
OBSERVE_BRIDGE = "  Observe gRPC, pre-captured frame (no render)"
ECHO_REF = "TCP echo 64 KiB"
SERVO_LOCAL = "servo step in process (observe + move_by 1 mm)"
SERVO_GRPC = "servo step gRPC (observe + move_by 1 mm)"
REPLAY_LOCAL = "replay driver paced in its own process (jitter)"
REPLAY_STREAMED = "replay StreamTwists 100 Hz (jitter)"
REPLAY_UNARY = "replay unary ApplyTwist 100 Hz (jitter)"


def _row(seconds: list[float], ref_seconds: list[float], ref: str) -> dict:
    p50, p99 = _percentiles_ms(seconds)
    r50, _ = _percentiles_ms(ref_seconds)
    return {"p50_ms": p50, "p99_ms": p99, "ratio": p50 / r50, "reference": ref, "n": len(seconds)}


def _measure(fns: dict[str, Callable[[], Any]], rounds: int, n: int, what: str) -> dict:
    """Samples (s) of each fn: a warm-up, then `rounds` alternating rounds of n calls each (the
    machine's load drifts; every row sees the same drift)."""
    for fn in fns.values():
        _time_calls(fn, 3, [])
    samples: dict[str, list[float]] = {k: [] for k in fns}
    for r in range(rounds):
        log(f"{what} round {r + 1}/{rounds} ({n} calls of each of {len(fns)})")
        for k, fn in fns.items():
            _time_calls(fn, n, samples[k])
    return samples


def observe_rows(
    args: argparse.Namespace, sim: Any, address: str, paced_address: str, paced_conn: Any
) -> tuple[dict, dict]:
    """(rows, summary) of part 1; every ratio is to the 64 KiB echo of the same run."""
    import grpc

    from rarbot import _core
    from rarbot.robots import serve
    from rarbot.robots.proto import robot_pb2 as pb
    from rarbot.robots.proto import robot_pb2_grpc as pb_grpc
    from rarbot.robots.server import _RobotServicer

    image = sim.observe()
    obs_bytes = int(np.asarray(image.rgb).nbytes + np.asarray(image.depth).nbytes)
    log(f"observation {image.height}x{image.width} RGB-D = {obs_bytes} bytes")
    paced_conn.send(("image", image.height, image.width))
    paced_conn.recv()
    echo_proc, echo_conn = _start_child(_echo_server)
    echo = EchoClient(echo_conn.recv())
    remote = _core.GrpcRobot(address)
    bridge = _core.GrpcRobot(paced_address)
    channel = grpc.insecure_channel(address)
    stub = pb_grpc.RobotStub(channel)
    # The server's handler without the transport: the servicer of an in-process server around
    # the in-process sim, called directly (its own port stays unused).
    local_server = serve(sim, "127.0.0.1:0")
    servicer = _RobotServicer(local_server)
    context = _DirectContext()
    reply = servicer.Observe(pb.Empty(), context)
    for robot in (remote, bridge):
        if robot.observe().height != image.height:
            raise RuntimeError(f"gRPC Observe of {robot.address}: not the sim's image size")
    obs_echo = f"TCP echo {obs_bytes / 1024:.0f} KiB (one observation)"
    fns: dict[str, Callable[[], Any]] = {
        ECHO_REF: lambda: echo.echo(ECHO_64K),
        obs_echo: lambda: echo.echo(obs_bytes),
        OBSERVE_LOCAL: sim.observe,
        OBSERVE_GRPC: remote.observe,
        OBSERVE_BRIDGE: bridge.observe,
        "  server Observe handler alone (sim, no transport)": lambda: servicer.Observe(
            pb.Empty(), context
        ),
        "  protobuf serialise ObserveReply": reply.SerializeToString,
        "  Now gRPC (C++ client, ~empty)": remote.now,
        "  Heartbeat gRPC (Python stub, empty)": lambda: stub.Heartbeat(pb.Empty(), timeout=2),
    }
    try:
        samples = _measure(fns, args.rounds, args.samples, "observe")
    finally:
        local_server.stop(grace=0.5)
        channel.close()
        echo.close()
        _stop_child(echo_proc, None)
    rows = {k: _row(v, samples[ECHO_REF], ECHO_REF) for k, v in samples.items()}
    transport = rows[OBSERVE_GRPC]["p50_ms"] - rows[OBSERVE_LOCAL]["p50_ms"]
    summary = {
        "observation_bytes": obs_bytes,
        "observe_transport_p50_ms": transport,
        "observe_transport_x_echo_64k": transport / rows[ECHO_REF]["p50_ms"],
        "observe_transport_x_echo_observation": transport / rows[obs_echo]["p50_ms"],
        "observe_goal_met": rows[OBSERVE_GRPC]["ratio"] <= OBSERVE_GOAL_X,
        "observe_bridge_goal_met": rows[OBSERVE_BRIDGE]["ratio"] <= OBSERVE_GOAL_X,
    }
    return rows, summary


def _jitter(starts_runs: list[list[float]], dt: float) -> dict:
    """Start intervals of each run pooled: p50/p99 of |interval - dt| and the achieved rate."""
    intervals, span, count = [], 0.0, 0
    for starts in starts_runs:
        s = np.asarray(starts)
        intervals.append(np.diff(s))
        span += float(s[-1] - s[0])
        count += len(s) - 1
    iv = np.concatenate(intervals)
    dev = 1e3 * np.abs(iv - dt)
    return {
        "p50_ms": float(np.percentile(dev, 50)),
        "p99_ms": float(np.percentile(dev, 99)),
        "max_ms": float(dev.max()),
        "rate_hz": count / span,
        "n": int(iv.size),
    }


def replay_rows(args: argparse.Namespace, address: str, conn: Any) -> dict:
    """Rows of part 2: p50/p99 are the start intervals' jitter; the ratio is of p99s, to the
    same driver paced in its own process without gRPC."""
    from rarbot import _core

    remote = _core.GrpcRobot(address)
    twist = _core.Twist(v=(0.01, 0.0, 0.0))
    twists = [twist] * args.twists
    runs: dict[str, list[list[float]]] = {"streamed": [], "unary": [], "local": []}
    remote.apply_twist(twist, REPLAY_DT)  # warm-up
    conn.send("starts")
    conn.recv()
    for r in range(args.replay_rounds):
        log(
            f"replay round {r + 1}/{args.replay_rounds}: {args.twists} twists at 100 Hz, "
            "streamed, unary and in the driver's process"
        )
        result, applied = remote.stream_twists(twists, REPLAY_DT)
        if not result.ok or applied != args.twists:
            raise RuntimeError(f"StreamTwists: {result.reason!r}, {applied} applied")
        conn.send("starts")
        runs["streamed"].append(conn.recv())
        for t in twists:
            result = remote.apply_twist(t, REPLAY_DT)
            if not result.ok:
                raise RuntimeError(f"ApplyTwist: {result.reason!r}")
        conn.send("starts")
        runs["unary"].append(conn.recv())
        conn.send(("local", args.twists, REPLAY_DT))
        runs["local"].append(conn.recv())
    stats = {k: _jitter(v, REPLAY_DT) for k, v in runs.items()}
    names = {"local": REPLAY_LOCAL, "streamed": REPLAY_STREAMED, "unary": REPLAY_UNARY}
    ref = stats["local"]["p99_ms"]
    return {
        names[k]: stats[k] | {"ratio": stats[k]["p99_ms"] / ref, "reference": REPLAY_LOCAL}
        for k in ("local", "streamed", "unary")
    }


def servo_rows(args: argparse.Namespace, sim: Any, address: str) -> dict:
    """Rows of part 3, ratios to the in-process servo step."""
    from rarbot import _core

    remote = _core.GrpcRobot(address)

    def mover(robot: Any) -> Callable[[], None]:
        sign = [1.0]

        def move() -> None:
            sign[0] = -sign[0]  # back and forth: the arm stays where it started
            result = robot.move_by(_core.Pose4(0.001 * sign[0], 0.0, 0.0, 0.0))
            if not result.ok:
                raise RuntimeError(f"move_by: {result.reason!r}")

        return move

    local_move, remote_move = mover(sim), mover(remote)
    fns = {
        SERVO_LOCAL: lambda: (sim.observe(), local_move()),
        SERVO_GRPC: lambda: (remote.observe(), remote_move()),
        "  move_by 1 mm in process": local_move,
        "  move_by 1 mm gRPC": remote_move,
    }
    samples = _measure(fns, args.rounds, args.servo_steps, "servo")
    return {k: _row(v, samples[SERVO_LOCAL], SERVO_LOCAL) for k, v in samples.items()}


def print_table(cpu: str, rows: dict) -> None:
    print(f"CPU: {cpu}")
    w = max(len(k) for k in rows)
    print(f"{'name':{w}s} {'p50 ms':>9s} {'p99 ms':>9s} {'ratio':>8s}  ratio to (p50; jitter: p99)")
    for k, r in rows.items():
        note = r["reference"]
        if "rate_hz" in r:
            note = f"{note}; {r['rate_hz']:.2f} Hz, max {r['max_ms']:.3f} ms"
        print(f"{k:{w}s} {r['p50_ms']:9.3f} {r['p99_ms']:9.3f} {r['ratio']:7.2f}x  {note}")


def print_goals(rows: dict, summary: dict) -> None:
    def verdict(met: bool) -> str:
        return "met" if met else "NOT met"

    g, b = rows[OBSERVE_GRPC], rows[OBSERVE_BRIDGE]
    print(
        f"goal Observe <= {OBSERVE_GOAL_X:g}x the 64 KiB echo: sim {g['ratio']:.2f}x -> "
        f"{verdict(summary['observe_goal_met'])}; pre-captured frame {b['ratio']:.2f}x -> "
        f"{verdict(summary['observe_bridge_goal_met'])}"
    )
    print(
        f"  gRPC minus in-process Observe (p50): {summary['observe_transport_p50_ms']:.3f} ms = "
        f"{summary['observe_transport_x_echo_64k']:.2f}x the 64 KiB echo, "
        f"{summary['observe_transport_x_echo_observation']:.2f}x the observation-sized echo"
    )
    for name, key in (("StreamTwists", REPLAY_STREAMED), ("unary ApplyTwist", REPLAY_UNARY)):
        r = rows[key]
        print(
            f"goal replay 100 Hz with p99 jitter <= {JITTER_GOAL_MS:g} ms, {name}: "
            f"{r['p99_ms']:.3f} ms at {r['rate_hz']:.2f} Hz -> "
            f"{verdict(r['p99_ms'] <= JITTER_GOAL_MS)}"
        )


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(
        prog="python -m rarbot.bench.robot_bridge_bench", description=__doc__
    )
    p.add_argument("--object", default=OBJECT, help="catalog object of the simulated arm")
    p.add_argument("--quick", action="store_true", help="few samples: a test of the bench (~10 s)")
    p.add_argument("--rounds", type=int, default=None, help="alternating rounds (default 5)")
    p.add_argument("--samples", type=int, default=None, help="Observe calls per round and row")
    p.add_argument("--servo-steps", type=int, default=None, help="servo steps per round and row")
    p.add_argument("--twists", type=int, default=None, help=f"twists per replay ({REPLAY_TWISTS})")
    p.add_argument("--replay-rounds", type=int, default=None, help="replays of each kind (2)")
    p.add_argument("--json", type=Path, default=None, help="write the figures here")
    p.add_argument("--out", type=Path, default=None, help="directory: robot_bridge_bench.json")
    args = p.parse_args(argv)
    quick = {"rounds": 2, "samples": 10, "servo_steps": 3, "twists": 40, "replay_rounds": 1}
    full = {
        "rounds": 5,
        "samples": 60,
        "servo_steps": 30,
        "twists": REPLAY_TWISTS,
        "replay_rounds": 2,
    }
    for k, v in (quick if args.quick else full).items():
        if getattr(args, k) is None:
            setattr(args, k, v)

    from rarbot import _core

    if _core is None or not hasattr(_core, "GrpcRobot"):
        raise RuntimeError("rarbot._core with GrpcRobot is not built (make build install)")
    from rarbot.robots.sim_driver import make_sim_driver

    t_start = time.monotonic()
    cpu = cpu_model()
    print(f"CPU: {cpu}", flush=True)
    log(
        f"starting `rarbot robot serve --driver sim --object {args.object}` and the paced "
        "driver's server (child processes)"
    )
    paced_proc, paced_conn = _start_child(_replay_server, 200, wait=False)
    server = SimServer(args.object)
    try:
        _wait_child(paced_proc, paced_conn)
        paced_address = paced_conn.recv()
        address = server.wait_ready()
        log(f"sim served at {address}, paced driver at {paced_address}; building the local sim")
        sim = make_sim_driver(args.object)
        rows, summary = observe_rows(args, sim, address, paced_address, paced_conn)
        rows |= servo_rows(args, sim, address)
        server.close()  # the replay runs with no sim in the background
        rows |= replay_rows(args, paced_address, paced_conn)
    finally:
        server.close()
        _stop_child(paced_proc, paced_conn)
    summary["replay_streamed_goal_met"] = rows[REPLAY_STREAMED]["p99_ms"] <= JITTER_GOAL_MS
    summary["replay_unary_goal_met"] = rows[REPLAY_UNARY]["p99_ms"] <= JITTER_GOAL_MS
    summary["seconds"] = time.monotonic() - t_start
    print()
    print_table(cpu, rows)
    print_goals(rows, summary)
    print(f"({args.object}; loopback 127.0.0.1; {summary['seconds']:.0f} s)")
    result = {"cpu": cpu, "quick": args.quick, "args": vars(args) | {"json": None, "out": None}}
    result |= {"rows": rows, "summary": summary}
    paths = [args.json] if args.json else []
    if args.out:
        paths.append(args.out / "robot_bridge_bench.json")
    for path in paths:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(result, indent=1))
    return result


if __name__ == "__main__":
    main()
