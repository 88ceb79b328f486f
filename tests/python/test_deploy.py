"""rarbot-deploy end to end on the simulator (C++ only at run time): a tiny 128x128 buffer, the
test TorchScript models, one catalog object, one episode. The models do not understand sim
images, so this checks the plumbing (flags, sim robot, records, results, summary), and that the
episode ends in a NAMED outcome, not success."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

from deploy_artefacts import make_deploy_artefacts

ROOT = Path(__file__).resolve().parents[2]
SIZE = 128


def deploy_binary() -> Path | None:
    """The most recently built rarbot-deploy (make build: build/cpp; a helper's build dir)."""
    found = [
        p
        for build in ("build/cpp", "build/runtime")
        if (p := ROOT / build / "cpp" / "apps" / "rarbot-deploy").is_file()
    ]
    return max(found, key=lambda p: p.stat().st_mtime) if found else None


def make_artefacts(tmp_path: Path) -> None:
    """The test models and a one-demo 128x128 buffer with their features, under tmp_path."""
    make_deploy_artefacts(tmp_path, SIZE, "mug_00")


def artefact_args(tmp_path: Path) -> list[str]:
    """rarbot-deploy's memory and model flags for the artefacts under tmp_path."""
    return [
        "--buffer",
        str(tmp_path / "buffer"),
        "--align-model",
        str(tmp_path / "align"),
        "--encoder-model",
        str(tmp_path / "encoder"),
    ]


def run_deploy(tmp_path: Path, *extra: str) -> subprocess.CompletedProcess:
    """One episode on the first training object (3 alignment iterations at most)."""
    return subprocess.run(
        [
            str(deploy_binary()),
            *artefact_args(tmp_path),
            "--objects",
            "split:train",
            "--max-objects",
            "1",
            "--episodes",
            "1",
            "--max-iterations",
            "3",
            *extra,
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )


@pytest.mark.slow
@pytest.mark.skipif(deploy_binary() is None, reason="rarbot-deploy not built (make build)")
def test_deploy_one_sim_episode(tmp_path):
    make_artefacts(tmp_path)
    out, records = tmp_path / "results.json", tmp_path / "episodes.jsonl"
    proc = run_deploy(tmp_path, "--out", str(out), "--records", str(records))
    assert proc.returncode == 0, proc.stderr + proc.stdout
    assert "[1/1] " in proc.stdout and "outcomes:" in proc.stdout
    results = json.loads(out.read_text())
    assert results["format"] == "rarbot.results" and len(results["episodes"]) == 1
    episode = results["episodes"][0]
    obj = episode["object"]
    assert episode["split"] == "train" and episode["outcome"] != "success" and episode["reason"]
    record = json.loads(records.read_text().splitlines()[0])
    assert record["format"] == "rarbot.episode" and record["object"] == obj
    assert record["outcome"] == episode["outcome"] and record["retrieved"]["object"] == "mug_00"
    assert (
        record["extra"]["task_success"] is False and record["extra"]["task_detail"]
    )  # the catalog's predicate
    # The alignment moves took simulated time, recorded beside the wall time.
    assert record["align_robot_s"] > 0 and record["align_s"] > 0


@pytest.mark.skipif(deploy_binary() is None, reason="rarbot-deploy not built (make build)")
def test_deploy_takes_the_refinement_flags_and_checks_them(tmp_path):
    make_artefacts(tmp_path)
    out = tmp_path / "results.json"
    ok = run_deploy(
        tmp_path, "--out", str(out), "--refine", "--fovy", "42", "--camera-xy", "0", "-0.07"
    )
    assert ok.returncode == 0, ok.stderr + ok.stdout
    assert len(json.loads(out.read_text())["episodes"]) == 1
    bad = run_deploy(tmp_path, "--refine", "--fovy", "0")
    assert bad.returncode != 0 and "RegistrationConfig.fovy_deg" in bad.stderr + bad.stdout


@pytest.mark.slow
@pytest.mark.skipif(deploy_binary() is None, reason="rarbot-deploy not built (make build)")
@pytest.mark.skipif(
    shutil.which("ffprobe") is None, reason="ffprobe missing (apt-get install ffmpeg)"
)
def test_deploy_video_has_frames_with_wrist_and_third_person_panels(tmp_path):
    make_artefacts(tmp_path)
    video, records = tmp_path / "run.mp4", tmp_path / "episodes.jsonl"
    proc = run_deploy(tmp_path, "--video", str(video), "--records", str(records))
    assert proc.returncode == 0, proc.stderr + proc.stdout
    assert f"video: {video}" in proc.stdout
    probe = subprocess.run(
        [
            "ffprobe",
            "-v",
            "error",
            "-count_frames",
            "-select_streams",
            "v:0",
            "-show_entries",
            "stream=nb_read_frames,width,height,codec_name",
            "-of",
            "json",
            str(video),
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    stream = json.loads(probe.stdout)["streams"][0]
    frames, width, height = int(stream["nb_read_frames"]), stream["width"], stream["height"]
    # [wrist RGB | wrist depth | third-person], 240 px high: three panels side by side.
    assert height == 240 and width >= 3 * 240, stream
    # One frame at the start, then one per 1/30 s of the simulated episode.
    record = json.loads(records.read_text().splitlines()[0])
    sim_s = record["align_robot_s"] + record["replay_robot_s"]
    assert sim_s > 0
    assert abs(frames - (1 + 30 * sim_s)) <= 2 + 0.05 * frames, (frames, sim_s)


def test_deploy_rejects_missing_flags():
    binary = deploy_binary()
    if binary is None:
        pytest.skip("rarbot-deploy not built (make build)")
    proc = subprocess.run([str(binary), "--objects", "split:all"], capture_output=True, text=True)
    assert proc.returncode != 0 and "--buffer" in (proc.stderr + proc.stdout)
