"""rarbot._core.Runtime from Python: the C++ episode loop drives a robot written in Python
(through the Robot trampoline, GIL released around the episode), real TorchScript models and a
real HDF5 buffer. The models read the pose the test robot encodes in its depth image."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from rarbot import _core
from rarbot.buffer import Demonstration, MemoryBuffer
from rarbot.runtime import RuntimeSettings, load_runtime

ROOT = Path(__file__).resolve().parents[2]
SIZE, OBJECTS, OFFSET = 8, 3, 10.0
pytestmark = pytest.mark.skipif(
    not hasattr(_core, "Runtime"), reason="rarbot._core built without the runtime"
)


def view(pose, obj: int) -> tuple[np.ndarray, np.ndarray]:
    rgb = np.zeros((SIZE, SIZE, 3), np.uint8)
    depth = np.full((SIZE, SIZE), 0.5, np.float32)
    depth[0, :4] = np.asarray(pose, np.float32) + OFFSET
    depth[0, 4] = obj + 1
    return rgb, depth


class PyKinematicRobot(_core.Robot):
    """A driver written in Python: exact motion, observations encoding its pose."""

    def __init__(self, obj: int):
        super().__init__()
        self.pose = np.array([0.3, 0.1, 0.3, 0.2])
        self.obj, self.twists, self.gripper, self.stops = obj, 0, [], 0

    def observe(self):
        return _core.RgbdImage(*view(self.pose, self.obj))

    def ee_pose(self):
        return _core.Pose4.from_numpy(self.pose)

    def move_to(self, target):
        self.pose = target.to_numpy()
        return _core.MoveResult.success()

    def apply_twist(self, twist, dt):
        T = _core.integrate_twist(
            _core.end_effector_to_se3(_core.Pose4.from_numpy(self.pose)), twist, dt
        )
        self.pose = _core.end_effector_from_se3(T).to_numpy()
        self.twists += 1
        return _core.MoveResult.success()

    def set_gripper(self, command):
        self.gripper.append(command)

    def stop(self):
        self.stops += 1


@pytest.fixture(scope="module")
def artefacts(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("runtime")
    subprocess.run(
        [
            sys.executable,
            str(ROOT / "tests/cpp/runtime/make_test_models.py"),
            str(root),
            str(SIZE),
            str(OBJECTS),
        ],
        check=True,
        capture_output=True,
    )
    encoder = torch.jit.load(str(root / "encoder" / "model.ts"))
    buffer = MemoryBuffer.create(root / "buffer")
    feats = {}
    for k in range(OBJECTS):
        b = np.array([0.4 + 0.01 * k, -0.05, 0.2, -0.3])
        poses = np.array([b + [0.05, 0, 0.05, 0.0], b + [0.1, 0, 0.05, 0.1]])
        obs = [view(p, k) for p in poses]
        rgb_b, depth_b = view(b, k)
        demo = Demonstration(
            object_id=f"object_{k}",
            object_class="thing",
            task="grasp",
            split="train",
            bottleneck_pose=b,
            bottleneck_rgb=rgb_b,
            bottleneck_depth=depth_b,
            obs_rgb=np.stack([o[0] for o in obs]),
            obs_depth=np.stack([o[1] for o in obs]),
            obs_pose=poses,
            obs_label=np.stack(
                [
                    _core.displacement_in_end_effector(
                        _core.Pose4.from_numpy(p), _core.Pose4.from_numpy(b)
                    ).to_numpy()
                    for p in poses
                ]
            ),
            traj_twist=np.tile([0.0, 0.0, 0.01, 0.0, 0.0, 0.0], (6, 1)),
            traj_gripper=np.array([0, 0, 0, 1, 1, 1.0]),
            dt=0.05,
        )
        name = buffer.append(demo)
        with torch.no_grad():

            def f(r, d):
                return encoder(torch.from_numpy(r)[None], torch.from_numpy(d)[None])[0].numpy()

            feats[name] = (np.stack([f(*o) for o in obs]), f(rgb_b, depth_b))
    buffer.write_features("onehot", "0123456789abcdef0123", feats)
    return root


def test_python_driver_runs_retrieve_align_replay(artefacts):
    rt = load_runtime(artefacts / "buffer", artefacts / "align", artefacts / "encoder")
    assert rt.num_demos == OBJECTS and rt.num_features == 2 * OBJECTS
    robot = PyKinematicRobot(obj=2)
    record = rt.run_episode(robot, 5)  # GIL released; every override re-acquires it
    assert record["outcome"] == "success", record["reason"]
    assert record["format"] == "rarbot.episode" and record["episode"] == 5
    assert record["retrieved"]["object"] == "object_2"
    assert record["replay_steps"] == 6 and robot.twists == 6
    assert robot.gripper == [0.0, 1.0] and robot.stops == 0
    assert set(record["iterations"][0]["timings_ms"]) == {"encode", "retrieve", "align", "command"}


def test_safety_limits_end_the_episode_and_stop_the_robot(artefacts):
    settings = RuntimeSettings()
    settings.safety.workspace_min, settings.safety.workspace_max = (
        (-1, -1, 0.25),
        (1, 1, 1),
    )  # bottleneck z = 0.2
    rt = load_runtime(artefacts / "buffer", artefacts / "align", artefacts / "encoder", settings)
    robot = PyKinematicRobot(obj=0)
    record = rt.run_episode(robot)
    assert record["outcome"] == "workspace_violation" and not record["success"]
    assert "workspace" in record["reason"] and robot.stops == 1


def test_missing_features_for_encoder_name_the_key(artefacts, tmp_path):
    import json
    import shutil

    enc = tmp_path / "encoder"
    shutil.copytree(artefacts / "encoder", enc)
    m = json.loads((enc / "manifest.json").read_text())
    m["encoder"]["weights_hash"] = "f" * 20
    (enc / "manifest.json").write_text(json.dumps(m))
    with pytest.raises(Exception, match="onehot"):
        load_runtime(artefacts / "buffer", artefacts / "align", enc)


def test_demos_without_features_are_refused_unless_allowed(artefacts, tmp_path):
    """A demo appended after the features were extracted could never be retrieved: loading
    refuses and names it; allowed, it is left out and a warning names it."""
    import shutil

    shutil.copytree(artefacts / "buffer", tmp_path / "buffer")
    buffer = MemoryBuffer.open(tmp_path / "buffer")
    added = buffer.append(buffer.load(buffer.names()[0]))
    args = (tmp_path / "buffer", artefacts / "align", artefacts / "encoder")
    # a second demo of the same object: kept only with every demo per object (by default the
    # memory keeps the first of each, RuntimeConfig.demos_per_object 1)
    every = RuntimeSettings(demos_per_object=0)
    with pytest.raises(
        ValueError, match=rf"lack 1 of the {OBJECTS + 1} demonstrations.*\({added}\)"
    ):
        load_runtime(*args, every)
    assert load_runtime(*args).demos_without_features == []  # the first demo of each object
    settings = RuntimeSettings(demos_per_object=0)
    settings.index.allow_demos_without_features = True
    with pytest.warns(UserWarning, match=rf"1 demos have no features .* left out .*: {added}$"):
        rt = load_runtime(*args, settings)
    assert rt.num_demos == OBJECTS and rt.demos_without_features == [added]
    assert load_runtime(artefacts / "buffer", *args[1:]).demos_without_features == []


def test_exact_index_matches_numpy_and_checks_shapes():
    rng = np.random.default_rng(0)
    feats = rng.normal(size=(500, 32)).astype(np.float32)
    index = _core.ExactCosineIndex(feats, np.arange(500, dtype=np.int32) // 5)
    q = rng.normal(size=32).astype(np.float32)
    rows, demos, scores = index.search(q, 5)
    normed = feats / np.linalg.norm(feats, axis=1, keepdims=True)
    expected = np.argsort(-(normed @ (q / np.linalg.norm(q))))[:5]
    np.testing.assert_array_equal(rows, expected)
    np.testing.assert_array_equal(demos, expected // 5)
    assert np.all(np.diff(scores) <= 0)
    with pytest.raises(ValueError, match="shape"):
        index.search(np.zeros(31, np.float32))
    with pytest.raises(ValueError):
        _core.ExactCosineIndex(feats, np.arange(10, dtype=np.int32))


def test_exact_index_searches_from_threads_match_a_lone_search():
    """search releases the GIL: Python threads searching one index at once run the C++ search
    concurrently, and each must get what a search on its own gets (k = 1, 5 and 100 take the
    three selection paths; 3000 rows are several blocks of scores)."""
    from concurrent.futures import ThreadPoolExecutor

    rng = np.random.default_rng(1)
    feats = rng.normal(size=(3000, 48)).astype(np.float32)
    index = _core.ExactCosineIndex(feats, np.arange(3000, dtype=np.int32) // 7)
    queries = rng.normal(size=(16, 48)).astype(np.float32)
    work = [(j, k) for j in range(len(queries)) for k in (1, 5, 100)]
    expected = {(j, k): index.search(queries[j], k) for j, k in work}

    def run(offset: int) -> int:
        wrong = 0
        for _ in range(20):
            for j, k in work[offset:] + work[:offset]:
                got = index.search(queries[j], k)
                same = zip(got, expected[(j, k)], strict=True)
                wrong += not all(np.array_equal(a, b) for a, b in same)
        return wrong

    with ThreadPoolExecutor(max_workers=4) as pool:
        wrong = list(pool.map(run, [0, 7, 19, 31]))
    assert wrong == [0, 0, 0, 0]


class SlowSimulatedRobot(PyKinematicRobot):
    """A Python driver with its own (simulated) clock: each twist takes dt of robot time, while
    the wall clock runs slower than that (as a simulator slower than real time)."""

    def __init__(self, obj: int, wall_s: float, jump_s: float = 0.0):
        super().__init__(obj)
        self.clock, self.wall_s, self.jump_s = 50.0, wall_s, jump_s

    def now(self):
        return self.clock

    def apply_twist(self, twist, dt):
        import time

        time.sleep(self.wall_s)
        self.clock += dt + self.jump_s
        return super().apply_twist(twist, dt)


def test_the_watchdog_reads_the_python_drivers_clock(artefacts):
    settings = RuntimeSettings()
    settings.safety.watchdog_s = 0.08  # above dt = 0.05 s of robot time
    rt = load_runtime(artefacts / "buffer", artefacts / "align", artefacts / "encoder", settings)
    slow = SlowSimulatedRobot(obj=1, wall_s=0.1)  # 0.1 s of wall time per step: over the period
    record = rt.run_episode(slow)
    assert record["outcome"] == "success", record["reason"]
    assert record["replay_robot_s"] == pytest.approx(6 * 0.05)
    assert record["replay_s"] >= 6 * 0.1  # wall time, recorded beside it
    jumpy = SlowSimulatedRobot(obj=1, wall_s=0.0, jump_s=1.0)
    record = rt.run_episode(jumpy)
    assert record["outcome"] == "watchdog" and "replay step" in record["reason"]
    assert jumpy.stops == 1
    assert _core.Robot.now(PyKinematicRobot(0)) > 0  # the default: wall time


@pytest.mark.skipif(
    not getattr(_core, "faiss_available", lambda: False)(), reason="built without FAISS"
)
@pytest.mark.parametrize("kind", ["faiss-hnsw", "faiss-ivf"])
def test_runtime_with_a_faiss_index(artefacts, kind):
    from rarbot.runtime import IndexSettings

    settings = RuntimeSettings(index=IndexSettings(kind=kind, ivf_nprobe=2))
    rt = load_runtime(artefacts / "buffer", artefacts / "align", artefacts / "encoder", settings)
    assert rt.index_kind == {"faiss-hnsw": "faiss_hnsw_flat", "faiss-ivf": "faiss_ivf_flat"}[kind]
    record = rt.run_episode(PyKinematicRobot(obj=2))
    assert record["outcome"] == "success", record["reason"]
    assert record["retrieved"]["object"] == "object_2"


def test_index_settings_reject_unknown_kinds(artefacts):
    from rarbot.runtime import IndexSettings

    with pytest.raises(ValueError, match="IndexSettings.kind = 'annoy'"):
        IndexSettings(kind="annoy")
    config = _core.IndexConfig()
    with pytest.raises(ValueError, match="expected exact, faiss-hnsw or faiss-ivf"):
        config.kind = "annoy"
    settings = RuntimeSettings(index=IndexSettings(kind="faiss-ivf", ivf_nprobe=0))
    with pytest.raises(Exception, match="ivf_nprobe = 0"):
        load_runtime(artefacts / "buffer", artefacts / "align", artefacts / "encoder", settings)


def test_runtime_settings_cover_the_cpp_config_and_convert_to_its_defaults():
    """RuntimeSettings takes its defaults from default-constructed C++ structs (one source);
    each bound field has a setting, and the defaults convert back to a default RuntimeConfig."""
    from dataclasses import fields

    from rarbot.runtime.config import (
        AlignSettings,
        DeadlineSettings,
        IndexSettings,
        SafetySettings,
    )

    def bound(obj) -> set[str]:
        return {n for n in dir(obj) if not n.startswith("_") and not callable(getattr(obj, n))}

    default = _core.RuntimeConfig()
    converted = RuntimeSettings().to_core()
    for part, settings in (
        ("align", AlignSettings),
        ("safety", SafetySettings),
        ("index", IndexSettings),
        ("deadlines", DeadlineSettings),
    ):
        assert {f.name for f in fields(settings)} == bound(getattr(default, part)), part
        for name in bound(getattr(default, part)):
            got, want = (
                getattr(getattr(converted, part), name),
                getattr(getattr(default, part), name),
            )
            if name in ("refine", "height"):  # C++ settings the Python side switches on
                got, want = got.enabled, want.enabled
            if name == "state":  # retrieval by the robot's state
                got, want = (
                    (got.filter, got.width_tolerance_m),
                    (want.filter, want.width_tolerance_m),
                )
            np.testing.assert_array_equal(got, want, err_msg=f"{part}.{name}")
    for name in ("replay", "handle_sigint", "intra_op_threads"):
        assert getattr(converted, name) == getattr(default, name), name
    assert SafetySettings().workspace_min is None  # the unbounded C++ box
    settings = RuntimeSettings()
    settings.align.refine = True
    settings.index.allow_demos_without_features = True
    assert settings.to_core().align.refine.enabled is True
    assert settings.to_core().index.allow_demos_without_features is True


def test_register_to_goal_checks_its_images_and_distrusts_a_view_without_structure():
    table = _core.RgbdImage(np.full((64, 64, 3), 128, np.uint8), np.full((64, 64), 0.3, np.float32))
    small = _core.RgbdImage(np.full((32, 32, 3), 128, np.uint8), np.full((32, 32), 0.3, np.float32))
    with pytest.raises(ValueError, match="live image 64x64 and goal image 32x32 differ"):
        _core.register_to_goal(table, small)
    config = _core.RegistrationConfig()
    config.gaussian_filter_size = 4
    with pytest.raises(ValueError, match="RegistrationConfig.gaussian_filter_size"):
        _core.register_to_goal(table, table, config)
    r = _core.register_to_goal(table, table)  # a flat table: nothing to register
    assert not r.ok and r.reason


def test_find_object_top_reads_the_height_from_depth_and_the_height_step_switches_on():
    depth = np.full((32, 32), 0.30, np.float32)
    depth[10:22, 10:22] = 0.18  # a 12 cm block under a camera 30 cm above the table
    image = _core.RgbdImage(np.zeros((32, 32, 3), np.uint8), depth)
    top = _core.find_object_top(image)
    assert top is not None
    assert top.pixels == 144
    assert abs(top.top_depth_m - 0.18) < 1e-6 and abs(top.table_depth_m - 0.30) < 1e-3
    flat = _core.RgbdImage(np.zeros((32, 32, 3), np.uint8), np.full((32, 32), 0.3, np.float32))
    assert _core.find_object_top(flat) is None
    config = _core.ObjectTopConfig()
    config.percentile = 2.0
    with pytest.raises(ValueError, match="ObjectTopConfig.percentile"):
        _core.find_object_top(image, config)
    settings = RuntimeSettings()
    assert settings.align.height is True  # the C++ default: on
    settings.align.height = False
    assert settings.to_core().align.height.enabled is False


def test_retrieval_state_settings_reach_the_runtime_and_a_bad_filter_is_named():
    from rarbot.runtime import StateSettings

    settings = RuntimeSettings()
    assert settings.align.state.filter == "holding-width"  # the C++ default
    settings.align.state = StateSettings(filter="off", width_tolerance_m=0.02)
    state = settings.to_core().align.state
    assert (state.filter, state.width_tolerance_m) == ("off", 0.02)
    with pytest.raises(ValueError, match="expected off, holding or holding-width"):
        StateSettings(filter="gripper")
