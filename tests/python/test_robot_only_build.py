"""The robot-only rarbot-deploy (make robot-build: no MuJoCo, no GL, no Python; CI builds it
before `make test`) drives the simulated arm through the reference plugin, and its episodes are
the episodes of the full build's binary with the simulator in process: the binary that runs on a
robot's computer is the same runtime."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

from deploy_artefacts import make_deploy_artefacts
from test_deploy import artefact_args, deploy_binary
from test_robot_bridge import OBJECT, comparable, sim_plugin

ROOT = Path(__file__).resolve().parents[2]
ROBOT_ONLY = ROOT / "build/robot/cpp/apps/rarbot-deploy"


@pytest.mark.skipif(not ROBOT_ONLY.is_file(), reason="robot-only build absent (make robot-build)")
@pytest.mark.skipif(deploy_binary() is None, reason="rarbot-deploy not built (make build)")
def test_robot_only_binary_drives_the_plugin_arm_like_the_simulator_in_process(tmp_path):
    needed = subprocess.run(["readelf", "-d", str(ROBOT_ONLY)], capture_output=True, text=True)
    assert "mujoco" not in needed.stdout and "libEGL" not in needed.stdout
    make_deploy_artefacts(tmp_path, 128, "mug_00")
    plugin = sim_plugin()
    assert plugin is not None
    config = tmp_path / "plugin.json"
    config.write_text(json.dumps({"object": OBJECT}))
    common = [
        *artefact_args(tmp_path),
        "--episodes",
        "2",
        "--max-iterations",
        "4",
    ]
    runs = {
        "robot_only": [
            str(ROBOT_ONLY),
            "--robot",
            f"plugin:{plugin}",
            "--robot-config",
            str(config),
        ],
        "in_process": [str(deploy_binary()), "--robot", "sim", "--objects", OBJECT],
    }
    records = {}
    for name, cmd in runs.items():
        path = tmp_path / f"{name}.jsonl"
        proc = subprocess.run(
            [*cmd, *common, "--records", str(path)], capture_output=True, text=True, timeout=300
        )
        assert proc.returncode == 0, proc.stderr + proc.stdout
        records[name] = [comparable(json.loads(line)) for line in path.read_text().splitlines()]
    assert len(records["robot_only"]) == 2
    assert records["robot_only"] == records["in_process"]
    # --robot sim is refused by name in the robot-only binary, not a crash.
    proc = subprocess.run(
        [str(ROBOT_ONLY), *common, "--robot", "sim"], capture_output=True, text=True
    )
    assert proc.returncode == 2 and "without the simulator" in proc.stderr
