"""rarbot-deploy end to end on the simulator (C++ only at run time): a tiny 128x128 buffer, the
test TorchScript models, one catalog object, one episode. The test aligner computes its output
from the depth pixels, so on sim images it never predicts "aligned": the episode must end in
align_max_iterations after exactly --max-iterations steps, each commanding the gain-scaled,
clipped prediction (AlignConfig's defaults), with the view changing as the arm moves, the one
demonstration retrieved, nothing replayed, and the results, records and summary agreeing.

rarbot-deploy is built by `make build` / `make test`; a missing binary fails the tests."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from deploy_artefacts import make_deploy_artefacts

ROOT = Path(__file__).resolve().parents[2]
SIZE = 128


def deploy_binary() -> Path:
    """The most recently built rarbot-deploy (make build: build/cpp; a helper's build dir)."""
    candidates = [
        ROOT / b / "cpp" / "apps" / "rarbot-deploy"
        for b in ("build/cpp", "build/runtime", *os.environ.get("RARBOT_DEPLOY_BUILDS", "").split())
    ]
    found = [p for p in candidates if p.is_file()]
    assert found, f"rarbot-deploy not built: none of {[str(p) for p in candidates]} (make build)"
    return max(found, key=lambda p: p.stat().st_mtime)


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


def check_servo_iterations(iterations: list[dict], max_iterations: int) -> None:
    """Each step commands the gain-scaled prediction, clipped to AlignConfig's per-step limits
    (the translation scaled as a vector, the rotation clamped), and the prediction changes from
    step to step because the arm moved and the wrist view with it."""
    from rarbot import _core

    cfg = _core.AlignConfig()
    assert [it["iteration"] for it in iterations] == list(range(max_iterations))
    for it in iterations:
        p, c = np.array(it["predicted"]), np.array(it["commanded"])
        assert it["demo"] == 0 and it["similarity"] == pytest.approx(1.0, abs=1e-5)
        assert it["registration"] is False  # no --refine
        want_t = cfg.gain * p[:3]
        want_t *= min(1.0, cfg.max_step_m / np.linalg.norm(want_t))
        np.testing.assert_allclose(c[:3], want_t, rtol=1e-5, atol=1e-9)
        want_r = np.clip(cfg.gain * p[3], -cfg.max_step_rad, cfg.max_step_rad)
        assert c[3] == pytest.approx(want_r, rel=1e-6)
        assert set(it["timings_ms"]) == {"encode", "retrieve", "align", "command"}
    # the test aligner's output here is far beyond the stop threshold: nothing stops early
    assert all(
        np.linalg.norm(it["predicted"][:3]) > 10 * cfg.stop_translation_m for it in iterations
    )
    predicted = np.array([it["predicted"] for it in iterations])
    assert np.all(np.abs(np.diff(predicted[:, :3], axis=0)).max(axis=1) > 1e-4)


@pytest.mark.slow
def test_deploy_one_sim_episode(tmp_path):
    make_artefacts(tmp_path)
    out, records = tmp_path / "results.json", tmp_path / "episodes.jsonl"
    proc = run_deploy(tmp_path, "--out", str(out), "--records", str(records))
    assert proc.returncode == 0, proc.stderr + proc.stdout
    assert "[1/1] " in proc.stdout and "outcomes: align_max_iterations=1" in proc.stdout
    results = json.loads(out.read_text())
    assert results["format"] == "rarbot.results" and results["robot"] == "sim"
    assert len(results["episodes"]) == 1
    episode = results["episodes"][0]
    obj = episode["object"]
    assert (episode["split"], episode["task"], episode["episode"]) == ("train", "grasp", 0)
    assert episode["outcome"] == "align_max_iterations" and episode["iterations"] == 3
    assert episode["success"] is False and "max_iterations = 3" in episode["reason"]
    assert episode["retrieved"] == "mug_00" and episode["task_detail"].startswith("lift ")
    assert results["summary"]["outcomes"] == {"align_max_iterations": 1}
    assert results["summary"]["by_object"][obj] == {
        "episodes": 1,
        "success": 0,
        "rate": 0.0,
        "split": "train",
        "task": "grasp",
    }
    lines = records.read_text().splitlines()
    assert len(lines) == 1
    record = json.loads(lines[0])
    assert record["format"] == "rarbot.episode" and record["object"] == obj
    assert record["outcome"] == episode["outcome"] and record["success"] is False
    retrieved = dict(record["retrieved"])
    assert retrieved.pop("similarity") == pytest.approx(1.0, abs=1e-5)
    assert retrieved == {"demo": 0, "name": "demo_00000", "object": "mug_00"}
    # not aligned, so nothing was replayed
    assert record["aligned"] is False and record["replay_steps"] == 0
    assert record["replay_robot_s"] == 0.0
    # the catalog's grasp predicate, on an object that was never lifted
    assert record["extra"]["task_success"] is False
    assert record["extra"]["task_detail"] == episode["task_detail"]
    check_servo_iterations(record["iterations"], 3)
    # The alignment moves took simulated time, recorded beside the wall time.
    assert record["align_robot_s"] > 0 and record["align_s"] > 0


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
def test_deploy_video_has_frames_with_wrist_and_third_person_panels(tmp_path):
    # ffmpeg is one of the set-up's packages (scripts/setup_system.sh)
    assert shutil.which("ffprobe"), "ffprobe missing (apt-get install ffmpeg)"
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


def test_deploy_refuses_a_buffer_collected_on_another_catalog_seed(tmp_path):
    make_deploy_artefacts(tmp_path, SIZE, "mug_00", catalog_seed=3)
    proc = run_deploy(tmp_path)  # --catalog-seed 0, the default
    assert proc.returncode == 2, proc.stderr + proc.stdout
    assert "demo_00000 (mug_00): collected on catalog seed 3, deployed with --catalog-seed 0" in (
        proc.stderr
    )
    assert "[1/1]" not in proc.stdout  # refused before any episode


def test_deploy_rejects_missing_flags():
    proc = subprocess.run(
        [str(deploy_binary()), "--objects", "split:all"], capture_output=True, text=True
    )
    assert proc.returncode != 0 and "--buffer" in (proc.stderr + proc.stdout)


def deploy(tmp_path: Path, *args: str) -> subprocess.CompletedProcess:
    """rarbot-deploy on the first training object, one episode, with exactly `args`' models."""
    return subprocess.run(
        [str(deploy_binary()), "--buffer", str(tmp_path / "buffer"), "--objects", "split:train"]
        + ["--max-objects", "1", "--episodes", "1", "--settle", "0.1", *args],
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_deploy_bc_guapo_and_the_refusals_that_name_file_and_field(tmp_path):
    make_artefacts(tmp_path)
    align, still = str(tmp_path / "align"), str(tmp_path / "align_still")
    policy, encoder = str(tmp_path / "policy_guapo"), str(tmp_path / "encoder")
    records = tmp_path / "episodes.jsonl"
    guapo = ["--method", "bc-guapo", "--policy-model", policy, "--max-steps", "4"]
    proc = deploy(tmp_path, *guapo, "--align-model", still, "--records", str(records))
    assert proc.returncode == 0, proc.stderr + proc.stdout
    assert "no retrieval, alignment align_still (no goal)" in proc.stdout
    record = json.loads(records.read_text())
    assert record["method"] == "bc-guapo" and record["aligned"] is True
    assert len(record["iterations"]) == 1 and len(record["policy_steps"]) == 4
    assert record["outcome"] == "success" and record["extra"]["goal"] == "none"
    for args, message in (
        (  # a goal-conditioned aligner given to bc-guapo
            [*guapo, "--align-model", align, "--encoder-model", encoder],
            f"{align}/manifest.json: field 'goal_conditioned': true (or absent)",
        ),
        (  # ... and without an encoder, refused by the runtime's loader the same way
            [*guapo, "--align-model", align],
            f"{align}/manifest.json: field 'goal_conditioned': true (absent)",
        ),
        (  # a non-goal aligner given to rar
            ["--align-model", still, "--encoder-model", encoder],
            f"{still}/manifest.json: field 'goal_conditioned': false",
        ),
        (  # a policy given to rar
            ["--align-model", align, "--encoder-model", encoder, "--policy-model", policy],
            f"--policy-model {policy}: --method rar runs no trained policy",
        ),
        (  # bc's export given to bc-guapo
            ["--method", "bc-guapo", "--align-model", still]
            + ["--policy-model", str(tmp_path / "policy_bc")],
            "policy_bc/manifest.json: field 'policy.method': expected \"bc-guapo\"",
        ),
    ):
        proc = deploy(tmp_path, *args)
        assert proc.returncode == 2, proc.stdout
        assert message in proc.stderr, proc.stderr
        assert "[1/1]" not in proc.stdout  # refused before any episode
