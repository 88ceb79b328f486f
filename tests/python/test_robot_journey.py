"""The whole journey on an arm served over gRPC, as a user with a real arm would make it: the
simulated arm served by `rarbot robot serve` (a child process, loopback), then, only through
grpc://: `rarbot teach` in a terminal (tmux; the test types the Enter presses while the
simulator's scripted hand plays the person), `rarbot replay` (the taught demonstration must do
the task from its bottleneck), `rarbot collect` of 100 observations killed halfway and resumed,
a tiny alignment network trained and exported, features extracted, and `rarbot-deploy --robot
grpc://...` running episodes on the object."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import grpc
import numpy as np
import pytest

from rarbot import _core
from rarbot import constants as C
from rarbot.robots.proto import robot_pb2 as pb
from rarbot.robots.proto import robot_pb2_grpc as pb_grpc
from rarbot.robots.sim_driver import make_sim_driver
from test_deploy import deploy_binary
from test_robot_bridge import served_sim

OBJECT, SCENE = "can_train_0", 3
PY = [sys.executable, "-m", "rarbot.cli"]


class Terminal:
    """A tmux session running one command; the test reads its screen and types into it."""

    def __init__(self, name: str, command: list[str], log: Path) -> None:
        self.name, self.log = name, log
        self.exit_file = log.with_suffix(".exit")
        script = " ".join(_quote(c) for c in command)
        shell = f"{script} 2>&1 | tee {_quote(str(log))}; echo ${{PIPESTATUS[0]}} > {_quote(str(self.exit_file))}"
        subprocess.run(
            ["tmux", "new-session", "-d", "-s", name, "-x", "220", "-y", "60", "bash", "-c", shell],
            check=True,
        )

    def screen(self) -> str:
        out = subprocess.run(
            ["tmux", "capture-pane", "-p", "-t", self.name], capture_output=True, text=True
        )
        return out.stdout + (self.log.read_text() if self.log.exists() else "")

    def wait_for(self, text: str, timeout: float = 60) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if text in self.screen():
                return
            if self.exit_file.exists():
                break
            time.sleep(0.1)
        raise AssertionError(f"{text!r} never appeared; screen:\n{self.screen()}")

    def type(self, *keys: str) -> None:
        subprocess.run(["tmux", "send-keys", "-t", self.name, *keys], check=True)

    def exit_code(self, timeout: float = 60) -> int:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.exit_file.exists() and self.exit_file.read_text().strip():
                return int(self.exit_file.read_text())
            time.sleep(0.1)
        raise AssertionError(f"the command did not end; screen:\n{self.screen()}")

    def close(self) -> None:
        subprocess.run(["tmux", "kill-session", "-t", self.name], capture_output=True)


def _quote(s: str) -> str:
    return "'" + s.replace("'", "'\\''") + "'"


def run(*argv: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([*PY, *argv], capture_output=True, text=True, timeout=timeout)


@pytest.mark.slow
def test_teach_collect_train_deploy_over_grpc(tmp_path):
    assert shutil.which("tmux"), "tmux missing: make test installs it (scripts/setup_system.sh)"
    memory = tmp_path / "memory"
    with served_sim("--seed", str(SCENE), obj=OBJECT) as (server, address):
        url = f"grpc://{address}"
        hand = pb_grpc.SimControlStub(grpc.insecure_channel(address))

        # 1. Teach, in a terminal: the person (the scripted hand) and the Enter presses.
        term = Terminal(
            f"rarbot-teach-{int(time.time() * 1000) % 10**9}",
            [
                *PY,
                "teach",
                "--robot",
                url,
                "--memory",
                str(memory),
                "--name",
                "can",
                "--task",
                "grasp",
                "--plot",
                str(tmp_path / "taught.png"),
                "--json",
                str(tmp_path / "taught.json"),
            ],
            tmp_path / "teach.log",
        )
        try:
            term.wait_for("then press Enter")
            assert hand.Hand(
                pb.HandRequest(phase="bottleneck", realtime_factor=4), timeout=60
            ).result.ok
            term.type("Enter")
            term.wait_for("press Enter when done")
            reply = hand.Hand(pb.HandRequest(phase="demonstrate"), timeout=120)
            assert reply.result.ok and reply.steps > 40, reply
            time.sleep(0.3)
            term.type("Enter")
            term.wait_for("Keep this demonstration?")
            term.type("k", "Enter")
            assert term.exit_code() == 0, term.screen()
        finally:
            term.close()
        taught = json.loads((tmp_path / "taught.json").read_text())
        assert taught["fidelity"]["max_position_m"] < 0.001 and not taught["problems"]
        assert (tmp_path / "taught.png").stat().st_size > 10_000

        # 2. The taught demonstration does the task from its bottleneck (same placement).
        r = run(
            "replay",
            "--robot",
            url,
            "--memory",
            str(memory),
            "--demo",
            "can",
            "--reset-seed",
            str(SCENE),
            "--json",
            str(tmp_path / "replay.json"),
        )
        assert r.returncode == 0, r.stdout + r.stderr
        assert json.loads((tmp_path / "replay.json").read_text())["task_success"]

        # 3. Collect 100 observations; killed halfway (SIGINT), resumed.
        hand.Reset(pb.ResetRequest(seed=SCENE), timeout=60)  # the object back in place
        collect = [
            *PY,
            "collect",
            "--robot",
            url,
            "--memory",
            str(memory),
            "--demo",
            "can",
            "--observations",
            "100",
            "--chunk",
            "10",
            "--check-every",
            "50",
            "--json",
            str(tmp_path / "collect.json"),
        ]
        proc = subprocess.Popen(collect, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        staging = memory / C.STAGING_DIR / "can"
        deadline = time.monotonic() + 120
        while len(list(staging.glob("chunk_*.npz"))) < 4 and time.monotonic() < deadline:
            assert proc.poll() is None, proc.communicate()
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
        assert proc.returncode == 130, out + err
        assert "--resume" in err
        r = subprocess.run([*collect, "--resume"], capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stdout + r.stderr
        report = json.loads((tmp_path / "collect.json").read_text())
        assert report["observations"] == 100 and 40 <= report["resumed_from"] < 100, report

    buffer = _core.MemoryBuffer.open(memory, verify_checksums=True)
    [entry] = buffer.entries
    assert entry["num_observations"] == 100 and buffer.ignored == []
    demo = buffer.load(entry["name"])
    assert len({tuple(p) for p in np.round(demo.obs_pose, 6)}) == 100  # no duplicate
    # Labels are the simulator's true poses: from each stored pose, the same simulated scene
    # (in this process) shows the stored image, and the label is that pose's way back to b^W.
    assert np.allclose(
        _core.displacements_in_end_effector(demo.obs_pose, demo.bottleneck_pose), demo.obs_label
    )
    sim = make_sim_driver(OBJECT, seed=SCENE)
    for i in (0, 33, 99):
        p = _core.Pose4(*demo.obs_pose[i])
        assert sim.move_to(p).ok
        reached = sim.ee_pose()
        assert max(abs(reached.x - p.x), abs(reached.y - p.y), abs(reached.z - p.z)) < 0.001
        assert np.mean(np.abs(np.asarray(sim.observe().depth) - demo.obs_depth[i])) < 0.002

    # 4. Train a tiny alignment network, export the encoder, extract the features.
    cfg = tmp_path / "align_tiny.yaml"
    cfg.write_text(
        "name: tiny\nimage_size: 128\nmodel: {backbone: compact-cnn, input_size: 32, "
        "compact_channels: [8, 16], hidden: [32]}\ntrain: {epochs: 2, batch_size: 32}\n"
    )
    models = tmp_path / "models"
    for argv in (
        [
            "train-align",
            "--buffer",
            str(memory),
            "--config",
            str(cfg),
            "--out",
            str(models / "align"),
            "--quiet",
        ],
        ["export-encoder", "--encoder", "colour_shape", "--out", str(models / "encoder")],
        ["extract-features", "--buffer", str(memory), "--encoder", "colour_shape"],
    ):
        r = run(*argv, timeout=600)
        assert r.returncode == 0, f"{argv[0]}: {r.stdout}\n{r.stderr}"

    # 5. rarbot-deploy drives the served arm: every episode is judged by the simulator.
    with served_sim("--seed", str(SCENE), obj=OBJECT) as (server, address):
        out = tmp_path / "results.json"
        r = subprocess.run(
            [
                str(deploy_binary()),
                "--robot",
                f"grpc://{address}",
                "--buffer",
                str(memory),
                "--align-model",
                str(models / "align"),
                "--encoder-model",
                str(models / "encoder"),
                "--episodes",
                "2",
                "--seed",
                str(SCENE),
                "--max-iterations",
                "8",
                "--out",
                str(out),
                "--records",
                str(tmp_path / "records.jsonl"),
            ],
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert r.returncode == 0, r.stdout + r.stderr
    records = [json.loads(line) for line in (tmp_path / "records.jsonl").read_text().splitlines()]
    assert len(records) == 2
    for rec in records:
        assert rec["retrieved"]["object"] == "can"  # the taught demonstration, over the bridge
        assert rec["outcome"] not in ("robot_failure", "watchdog", "observation_invalid"), rec
        assert "task_success" in rec["extra"]
    assert json.loads(out.read_text())["robot"] == f"grpc://{address}"


def test_journey_deploy_only_needs_the_memory_and_both_models(tmp_path, capsys):
    """--memory/--align-model/--encoder-model (deploy what was trained elsewhere on every arm):
    all three or none, each an existing path; refused before any arm starts."""
    from rarbot.robots.franka.journey import main

    (tmp_path / "mem").mkdir()
    with pytest.raises(SystemExit) as e:
        main(["--out", str(tmp_path / "out"), "--memory", str(tmp_path / "mem")])
    assert e.value.code == 2
    assert "--align-model, --encoder-model missing" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(
            ["--out", str(tmp_path / "out"), "--memory", str(tmp_path / "mem")]
            + ["--align-model", str(tmp_path / "nope"), "--encoder-model", str(tmp_path)]
        )
    assert f"--align-model {tmp_path / 'nope'}: no such file" in capsys.readouterr().err
    assert not (tmp_path / "out" / "franka").exists()
