"""rarbot eval-align: the C++ runtime's ServoLoop with the oracle goal on the simulator, measured
against the scene's true bottleneck. Real tiny runs: a buffer of two catalog objects' demos
with a stand-in encoder's features, and TorchScript aligners whose behaviour is known (one that
predicts zero: aligned at once where the arm starts; one that always asks for 2 cm down: never
converges), so the error each trial must report is computed here from the scene alone."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

# Loaded at collection, before any test makes a renderer: importing torchvision (which pulls in
# triton through torch._dynamo) AFTER an EGL renderer exists segfaults inside the native libraries
# (repro: make_robot(...) then `import torchvision`), and test_align_model needs torchvision.
import torch
import torchvision  # noqa: F401

from deploy_artefacts import ENCODER_HASH, ENCODER_NAME
from rarbot import _core
from rarbot import constants as C
from rarbot.align.evaluate import (
    apply_displacement,
    displacement_in_ee,
    evaluate_in_sim,
    network_stop_pose,
    within_bar,
)
from rarbot.buffer import Demonstration, MemoryBuffer
from rarbot.eval.protocol import episode_seed
from rarbot.testing.standin_models import alignment_io, write_model

ROOT = Path(__file__).resolve().parents[2]
SIZE = 128  # the simulator's wrist camera (WorldConfig)
MUG, CAN = "mug_train_0", "can_train_0"  # rotational symmetry 1 (none) and 0 (continuous)
# The mug's demo recorded its bottleneck 1 cm beside the catalog's (a catalog changed since
# collection): the goal is where the demo's image was taken, so the error is measured to it.
MUG_SHIFT = np.array([0.01, 0.0, 0.0, 0.0])
DOWN = -0.02  # the "down" aligner's constant d_z (m)


class ZeroAlign(torch.nn.Module):
    def forward(self, rgb_live, depth_live, rgb_goal, depth_goal):
        return torch.zeros(depth_live.shape[0], 4)


class DownAlign(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.dz = DOWN

    def forward(self, rgb_live, depth_live, rgb_goal, depth_goal):
        out = torch.zeros(depth_live.shape[0], 4)
        out[:, 2] = self.dz
        return out


def _demo(spec, placement, b_obj, rng) -> Demonstration:
    rgb = rng.integers(0, 255, (2, SIZE, SIZE, 3), dtype=np.uint8)
    depth = np.full((2, SIZE, SIZE), 0.5, np.float32)
    x, y, yaw = placement
    b = apply_displacement(np.array([x, y, 0.0, yaw]), b_obj)
    return Demonstration(
        object_id=spec.name,
        object_class=spec.object_class,
        task=spec.task,
        split=spec.split,
        bottleneck_pose=b,
        bottleneck_rgb=rgb[0],
        bottleneck_depth=depth[0],
        obs_rgb=rgb,
        obs_depth=depth,
        obs_pose=np.stack([b, b]),
        obs_label=np.zeros((2, 4)),
        traj_twist=np.zeros((3, 6)),
        traj_gripper=np.zeros(3),
        dt=0.05,
        attributes={C.ATTRS_PLACEMENT: list(placement)},
    )


@pytest.fixture(scope="module")
def artefacts(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("eval_align")
    subprocess.run(
        [sys.executable, str(ROOT / "tests/cpp/runtime/make_test_models.py"), str(out), "128", "3"],
        check=True,
        capture_output=True,
    )
    io = alignment_io(SIZE)
    write_model(ZeroAlign(), out / "align_zero", "alignment", SIZE, *io)
    write_model(DownAlign(), out / "align_down", "alignment", SIZE, *io)
    catalog = _core.Catalog.procedural(0)
    rng = np.random.default_rng(0)
    buffer = MemoryBuffer.create(out / "buffer")
    encoder = torch.jit.load(str(out / "encoder" / "model.ts"))
    features = {}
    for name, placement, shift in ((MUG, (0.05, -0.03, 0.4), MUG_SHIFT), (CAN, (0, 0, 0), 0)):
        spec = catalog.get(name)
        b_obj = np.asarray(spec.bottleneck_in_object.to_numpy()) + shift
        demo = _demo(spec, placement, b_obj, rng)
        with torch.no_grad():
            f = encoder(torch.from_numpy(demo.obs_rgb), torch.from_numpy(demo.obs_depth)).numpy()
        features[buffer.append(demo)] = (f, f[0])
    buffer.write_features(ENCODER_NAME, ENCODER_HASH, features)
    return out


def scene(name: str, seed: int, shift=0.0) -> tuple[np.ndarray, np.ndarray]:
    """(start pose, true bottleneck b^W) of the protocol's scene `seed`, from a world of its own."""
    world = _core.World(_core.Catalog.procedural(0).get(name))
    world.reset(seed)
    b_obj = np.asarray(world.object.bottleneck_in_object.to_numpy()) + shift
    b = apply_displacement(np.asarray(world.object_pose().to_numpy()), b_obj)
    return np.asarray(world.start_pose().to_numpy()), b


def run(artefacts: Path, align: str, **kw) -> dict:
    return evaluate_in_sim(
        artefacts / align,
        artefacts / "buffer",
        encoder_model=artefacts / "encoder",
        splits=("train",),
        progress=False,
        **kw,
    )


def test_trials_are_the_runtimes_episodes_measured_to_the_true_bottleneck(artefacts, tmp_path):
    records = tmp_path / "episodes.jsonl"
    res = run(artefacts, "align_zero", trials=2, seed=7, records_path=records)
    trials = res["trials"]
    # the protocol's loop: objects in the buffer's order, its episode indices and seeds
    assert [t["object"] for t in trials] == [MUG, MUG, CAN, CAN]
    assert [t["episode"] for t in trials] == [0, 1, 2, 3]
    assert [t["seed"] for t in trials] == [episode_seed(7, i) for i in range(4)]
    lines = [json.loads(line) for line in records.read_text().splitlines()]
    assert len(lines) == 4
    for t, record in zip(trials, lines, strict=True):
        # the figures are the record's: the zero aligner stops at its first iteration
        assert record["extra"]["goal"] == "oracle" and record["replay_steps"] == 0
        assert t["iterations"] == len(record["iterations"]) == 1
        assert t["outcome"] == record["outcome"] == "success" and t["aligned"]
        assert t["goal_demo"] == record["retrieved"]["name"]
        assert record["retrieved"]["object"] == t["object"]  # its own demo, not retrieval's
        assert record["seed"] == t["seed"]
        # ... and the arm stayed where the scene started it: the error is the start's to b^W
        start, b = scene(t["object"], t["seed"], MUG_SHIFT if t["object"] == MUG else 0.0)
        assert np.allclose(t["bottleneck"], b, atol=1e-5)
        assert np.allclose(t["final_pose"], start, atol=1e-3)
        d = displacement_in_ee(start, b)
        assert t["raw_trans_mm"] == pytest.approx(1000 * np.linalg.norm(d[:3]), abs=0.5)
        assert t["raw_rot_deg"] == pytest.approx(abs(np.degrees(d[3])), abs=0.1)
        assert t["raw_trans_mm"] > 300 and not t["success"]
        assert t["refinement"] == "" and t["refine_steps"] == 0
    mug, can = trials[0], trials[2]
    assert (mug["symmetry"], can["symmetry"]) == (1, 0)
    assert mug["trans_mm"] == pytest.approx(mug["raw_trans_mm"], abs=1e-3)
    # a can's bottleneck turned about its axis is as good: measured to the nearest one
    assert can["trans_mm"] <= can["raw_trans_mm"] and can["rot_deg"] == 0
    assert trials[0]["seed"] != trials[1]["seed"]
    assert trials[0]["raw_trans_mm"] != pytest.approx(trials[1]["raw_trans_mm"], abs=1e-3)
    s = res["train"]
    assert (s["trials"], s["success_rate"], s["aligned_rate"]) == (4, 0.0, 1.0)
    assert s["outcomes"] == {"success": 4} and s["iterations_max"] == 1
    assert res["per_object_success"] == {MUG: 0.0, CAN: 0.0}
    assert (res["goal"], res["trials_per_object"], res["refine"]) == ("oracle", 2, False)


def test_a_trial_that_hits_max_iterations_is_reported_as_such(artefacts, tmp_path):
    """The eval-align CLI: the 'down' aligner never meets the stop rule; the C++ loop stops at
    --max-iterations, 3 moves of gain * 2 cm down from the start."""
    from rarbot.cli import main

    out = tmp_path / "eval.json"
    argv = ["eval-align", "--model", str(artefacts / "align_down"), "--buffer"]
    argv += [str(artefacts / "buffer"), "--encoder-model", str(artefacts / "encoder")]
    argv += ["--splits", "train", "--objects", MUG, "--trials", "1", "--max-iterations", "3"]
    assert main([*argv, "--out", str(out)]) == 0
    res = json.loads(out.read_text())
    (t,) = res["trials"]
    assert t["outcome"] == "align_max_iterations" and not t["aligned"] and not t["success"]
    assert t["iterations"] == 3 and "max_iterations = 3" in t["reason"]
    assert res["train"]["outcomes"] == {"align_max_iterations": 1}
    assert res["train"]["aligned_rate"] == 0.0 and res["max_iterations"] == 3
    (record,) = [json.loads(x) for x in out.with_suffix(".jsonl").read_text().splitlines()]
    assert len(record["iterations"]) == 3
    gain = _core.AlignConfig().gain
    assert [it["commanded"][2] for it in record["iterations"]] == pytest.approx([gain * DOWN] * 3)
    start, b = scene(MUG, t["seed"], MUG_SHIFT)
    final = start + np.array([0, 0, 3 * gain * DOWN, 0])
    tolerance_m = _core.SimRobotConfig().position_tolerance
    assert np.allclose(t["final_pose"][:3], final[:3], atol=tolerance_m)
    assert np.allclose(t["bottleneck"], b, atol=1e-5)
    d = displacement_in_ee(t["final_pose"], b)
    tolerance_mm = 0.01  # the trial's pose is rounded to the micrometre
    assert t["raw_trans_mm"] == pytest.approx(1000 * np.linalg.norm(d[:3]), abs=tolerance_mm)
    assert out.with_suffix(".png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_refine_runs_the_runtimes_refinement(artefacts):
    """--refine reaches the C++ ServoLoop::Refine (the record says how it ended); the error
    where the network stopped is measured too."""
    res = run(artefacts, "align_zero", trials=1, objects=(MUG,), refine=True)
    (t,) = res["trials"]
    assert t["refinement"] and t["aligned"] and res["refine"]
    assert t["iterations"] >= 2  # the network's one, then the registration's
    start, b = scene(MUG, t["seed"], MUG_SHIFT)
    expected = 1000 * np.linalg.norm(displacement_in_ee(start, b)[:3])
    tolerance_mm = 1000 * _core.SimRobotConfig().position_tolerance * (1 + t["refine_steps"])
    assert t["network_trans_mm"] == pytest.approx(expected, abs=tolerance_mm)


def test_network_stop_pose_undoes_the_executed_registration_steps():
    p0 = np.array([0.1, -0.2, 0.4, 0.3])
    s1, s2 = np.array([0.01, 0.02, -0.005, 0.1]), np.array([-0.003, 0.004, 0.002, -0.05])
    final = apply_displacement(apply_displacement(p0, s1), s2)

    def it(commanded, registration):
        return {"commanded": list(commanded), "registration": registration}

    record = {
        "aligned": True,
        "iterations": [it([0.2, 0, 0, 0], False), it(s1, True), it(s2, True), it([0] * 4, True)],
    }
    pose, steps = network_stop_pose(final, record)
    assert steps == 2 and np.allclose(pose, p0, atol=1e-12)
    pose, steps = network_stop_pose(final, {**record, "aligned": False})
    assert steps == 0 and np.allclose(pose, final)


def test_eval_align_names_what_is_wrong(artefacts, capsys):
    from rarbot.cli import main

    argv = ["eval-align", "--model", str(artefacts / "align_zero"), "--buffer"]
    argv += [str(artefacts / "buffer"), "--encoder-model", str(artefacts / "encoder")]
    assert main([*argv, "--splits", "inter"]) == 2
    assert "no demonstrations with split in ('inter',)" in capsys.readouterr().err
    # a non-goal aligner has nothing to align to the demo's bottleneck with
    assert main([*argv[:2], str(artefacts / "align_still"), *argv[3:]]) == 2
    assert "field 'goal_conditioned': false" in capsys.readouterr().err


def test_displacement_round_trip():
    rng = np.random.default_rng(0)
    for _ in range(20):
        p = np.r_[rng.normal(size=3), rng.uniform(-np.pi, np.pi)]
        b = np.r_[rng.normal(size=3), rng.uniform(-np.pi, np.pi)]
        np.testing.assert_allclose(apply_displacement(p, displacement_in_ee(p, b)), b, atol=1e-12)


def test_the_success_bar_is_a_json_bool():
    """eval-align --out writes the trials as JSON: a trial within the bar must be a Python bool
    (numpy's made the whole run end in a TypeError once any trial succeeded)."""
    import json

    assert json.dumps([within_bar(1.0, 0.5), within_bar(1.0, 5.0), within_bar(9.0, 0.5)]) == (
        "[true, false, false]"
    )
