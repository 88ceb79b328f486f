"""The gRPC robot bridge benchmark (rarbot.bench.robot_bridge_bench) in its --quick mode: it
starts its servers (loopback only), measures every row and writes them all as finite positive
figures; a bench that silently lost a row or timed nothing would fail here."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

core = pytest.importorskip("rarbot._core")
pytest.importorskip("grpc")

ROWS = (
    "TCP echo 64 KiB",
    "TCP echo 112 KiB (one observation)",
    "Observe in process (sim)",
    "Observe gRPC (C++ client, sim server child)",
    "  Observe gRPC, pre-captured frame (no render)",
    "  server Observe handler alone (sim, no transport)",
    "  protobuf serialise ObserveReply",
    "  Now gRPC (C++ client, ~empty)",
    "  Heartbeat gRPC (Python stub, empty)",
    "servo step in process (observe + move_by 1 mm)",
    "servo step gRPC (observe + move_by 1 mm)",
    "  move_by 1 mm in process",
    "  move_by 1 mm gRPC",
    "replay driver paced in its own process (jitter)",
    "replay StreamTwists 100 Hz (jitter)",
    "replay unary ApplyTwist 100 Hz (jitter)",
)


@pytest.mark.skipif(
    core is None or not hasattr(core, "GrpcRobot"), reason="_core.GrpcRobot not built"
)
def test_quick_bench_writes_every_row(tmp_path):
    out = tmp_path / "bridge.json"
    proc = subprocess.run(
        [sys.executable, "-m", "rarbot.bench.robot_bridge_bench", "--quick", "--json", str(out)],
        capture_output=True,
        text=True,
        timeout=120,  # --quick takes ~15 s; the margin is for a loaded CI machine
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert proc.stdout.splitlines()[0].startswith("CPU: "), proc.stdout[:500]
    result = json.loads(out.read_text())
    rows = result["rows"]
    assert set(rows) == set(ROWS), f"rows: expected {sorted(ROWS)}, got {sorted(rows)}"
    for name, row in rows.items():
        for key in ("p50_ms", "p99_ms", "ratio") + (("rate_hz",) if "jitter" in name else ()):
            value = row[key]
            assert isinstance(value, float) and math.isfinite(value) and value > 0, (
                f"{name}: {key}: expected a finite number > 0, got {value!r}"
            )
        assert row["p99_ms"] >= row["p50_ms"], f"{name}: p99 below p50: {row}"
        assert row["n"] > 0, f"{name}: no samples"
    assert result["summary"]["observation_bytes"] == 128 * 128 * 7  # RGB uint8 + depth float32
