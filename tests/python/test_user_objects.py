"""User object specs (docs/objects.md) through the Python side: ObjectSpec.params as a live
mapping, the one --objects resolver (names, splits, spec files, directories) behind every
command, the errors that name the spec file and the field, and a spec object that loads,
renders and succeeds through `rarbot collect`. Meshes are written by the tests."""

from __future__ import annotations

import json
from collections.abc import MutableMapping
from pathlib import Path

import h5py
import pytest

from rarbot import _core, cli

if not hasattr(_core, "resolve_objects"):
    pytest.skip("rarbot._core was built without the simulator", allow_module_level=True)


def write_box_obj(path: Path, hx: float, hy: float, hz: float, z0: float = 0.0) -> None:
    """A box mesh (OBJ, outward faces): half extents hx, hy, hz, base at z0."""
    v = [(x, y, z) for z in (z0, z0 + 2 * hz) for y in (-hy, hy) for x in (-hx, hx)]
    faces = [(1, 3, 4, 2), (5, 6, 8, 7), (1, 2, 6, 5), (3, 7, 8, 4), (1, 5, 7, 3), (2, 4, 8, 6)]
    lines = [f"v {x} {y} {z}" for x, y, z in v] + ["f " + " ".join(map(str, f)) for f in faces]
    path.write_text("\n".join(lines) + "\n")


def write_spec(path: Path, **fields) -> Path:
    spec = {"class": "box", "mesh": "box.obj", "params": {"grasp_z": 0.04}, **fields}
    path.write_text(json.dumps(spec))
    return path


@pytest.fixture
def objects_dir(tmp_path) -> Path:
    d = tmp_path / "mine"
    d.mkdir()
    write_box_obj(d / "box.obj", 0.025, 0.03, 0.04)
    write_spec(d / "tea_box.json", name="tea_box", rgba=[0.9, 0.3, 0.1, 1])
    write_spec(d / "b_box.json", name="b_box", split="intra")
    return d


def test_params_is_a_live_mapping(objects_dir):
    spec = _core.load_user_object(objects_dir / "tea_box.json")
    params = spec.params
    assert isinstance(params, MutableMapping)
    params["lift_height"] = 0.3  # was a copy: the assignment was lost
    spec.params["hold_time"] = 1.5
    assert spec.params["lift_height"] == 0.3 and spec.params["hold_time"] == 1.5
    assert dict(spec.params)["lift_height"] == 0.3 and "grasp_z" in spec.params
    assert spec.params.get("nope") is None and spec.params.get("nope", 7.0) == 7.0
    del spec.params["hold_time"]
    assert "hold_time" not in spec.params
    with pytest.raises(KeyError):
        spec.params["nope"]
    with pytest.raises(TypeError):
        spec.params["lift_height"] = "0.3"
    spec.params = {"lift_height": 0.2, "hold_time": 2.0, "grasp_z": 0.04}
    assert dict(spec.params) == {"lift_height": 0.2, "hold_time": 2.0, "grasp_z": 0.04}
    # A view outlives the expression that made it (it keeps its spec alive).
    view = _core.load_user_object(objects_dir / "tea_box.json").params
    assert view["grasp_z"] == pytest.approx(0.04)
    # The world reads what was assigned.
    spec = _core.load_user_object(objects_dir / "tea_box.json")
    spec.params["lift_height"] = 0.25
    assert _core.World(spec).object.params["lift_height"] == 0.25


def test_one_resolver_mixes_names_splits_files_and_directories(objects_dir):
    from rarbot.experiments.methods import resolve_objects as experiment_objects
    from rarbot.sim.catalog import resolve_objects
    from rarbot.sim.world import object_spec

    specs = resolve_objects(["can_train_0", str(objects_dir), "split:inter"])
    assert [s.name for s in specs[:3]] == ["can_train_0", "b_box", "tea_box"]  # file order
    assert len(specs) == 13 and specs[1].split == "intra"
    # rarbot-deploy's comma-separated form, and a Path
    assert [s.name for s in resolve_objects(f"can_train_0,{objects_dir / 'tea_box.json'}")] == [
        "can_train_0",
        "tea_box",
    ]
    assert object_spec(objects_dir / "tea_box.json").name == "tea_box"
    with pytest.raises(ValueError, match="closest: can_train_0"):
        resolve_objects(["can_trian_0"])
    with pytest.raises(ValueError, match="two objects named 'tea_box'"):
        resolve_objects([str(objects_dir / "tea_box.json"), str(objects_dir)])
    # rarbot experiment shards by object: a directory becomes its spec files
    assert experiment_objects(["can_train_0", str(objects_dir)]) == [
        "can_train_0",
        str(objects_dir / "b_box.json"),
        str(objects_dir / "tea_box.json"),
    ]


def test_errors_name_the_spec_file_and_the_field(objects_dir):
    from rarbot.eval.protocol import EvalConfig
    from rarbot.sim.catalog import resolve_objects

    cases = {
        "typo.json": ({"rotatonal_symmetry": 0}, "did you mean rotational_symmetry?"),
        "mass.json": ({"mass": "0.3"}, 'field mass: expected a number, got a string ("0.3")'),
        "param.json": (
            {"params": {"grasp_z": 0.04, "lift_hieght": 0.2}},
            "field params.lift_hieght: unknown parameter (did you mean lift_height?)",
        ),
        "class.json": ({"class": "cann"}, 'field class: unknown class "cann" (did you mean can?)'),
    }
    bad = objects_dir.parent / "bad"
    bad.mkdir()
    write_box_obj(bad / "box.obj", 0.025, 0.03, 0.04)
    for name, (fields, message) in cases.items():
        path = write_spec(bad / name, name="x", **fields)
        with pytest.raises(RuntimeError) as err:
            _core.load_user_object(path)
        assert message in str(err.value) and name in str(err.value)
    # rarbot eval: a wrong spec or name is a message before any model loads (it was an
    # IndexError traceback after loading them).
    cfg = EvalConfig(buffer=Path("unused"), align_model=Path("a"), encoder_model=Path("e"))
    cfg.objects = [str(bad / "mass.json")]
    with pytest.raises(ValueError, match="mass.json: field mass"):
        cfg.validate()
    cfg.objects = ["can_trian_0"]
    with pytest.raises(ValueError, match="closest: can_train_0"):
        cfg.validate()
    cfg.objects = [str(objects_dir / "tea_box.json"), "can_train_0"]
    cfg.validate()
    assert len(resolve_objects(cfg.objects)) == 2


def test_eval_cli_refuses_a_bad_spec_without_a_traceback(objects_dir, tmp_path):
    (objects_dir / "broken.json").write_text(json.dumps({"name": "x", "class": "box"}))
    argv = ["eval", "--buffer", str(tmp_path / "none"), "--align-model", "a"]
    argv += ["--encoder-model", "e", "--objects", str(objects_dir)]
    with pytest.raises(SystemExit, match="broken.json: give exactly one of the fields mesh"):
        cli.main(argv)


def test_sim_catalog_draws_the_users_objects(objects_dir, tmp_path, capsys):
    out = tmp_path / "mine.png"
    assert cli.main(["sim", "catalog", "--objects", str(objects_dir), "--out", str(out)]) == 0
    listed = capsys.readouterr().out
    assert "tea_box" in listed and "b_box" in listed and "can_train_0" not in listed
    assert out.stat().st_size > 1000
    assert cli.main(["sim", "catalog", "--objects", str(objects_dir / "none.json")]) == 2
    assert "no such spec file" in capsys.readouterr().err


def test_a_spec_object_renders_centred_and_its_grasp_succeeds_through_collect(
    objects_dir, tmp_path
):
    import numpy as np

    from rarbot.sim.catalog import object_views

    spec = _core.load_user_object(objects_dir / "tea_box.json")
    # Only a grasp point given: the catalog's bottleneck puts the object in the view's centre.
    wrist, _ = object_views(spec, 0)
    background = np.median(wrist[:8].reshape(-1, 3), axis=0)
    mask = np.abs(wrist.astype(int) - background).sum(axis=2) > 60
    ys, xs = np.nonzero(mask)
    assert mask.sum() > 200
    h, w = mask.shape
    assert abs(ys.mean() - h / 2) < h / 8 and abs(xs.mean() - w / 2) < w / 8
    out = tmp_path / "buf"
    argv = ["collect", "--out", str(out), "--objects", str(objects_dir / "tea_box.json")]
    assert cli.main([*argv, "--observations", "4"]) == 0  # 1 when the expert's demo fails
    (file,) = sorted(out.glob("demo_*.h5"))
    with h5py.File(file, "r") as f:
        attrs = json.loads(f.attrs["attributes_json"])
        assert f.attrs["object_id"] == "tea_box"
    assert attrs["demo_success"] is True, attrs["demo_detail"]
    assert "catalog_seed" not in attrs  # a user object comes from no procedural catalog


def test_rarbot_deploy_takes_spec_files_and_directories(objects_dir, tmp_path):
    """rarbot-deploy resolves --objects (the C++ sim::ResolveObjects) before it loads a model:
    a wrong spec is its message, a good one passes on to the next check (it said "unknown
    object")."""
    import subprocess

    from test_deploy import deploy_binary

    empty = tmp_path / "empty"
    empty.mkdir()
    write_spec(objects_dir.parent / "bad.json", name="x", mesh="mine/box.obj", mass="0.3")

    def run(objects: str) -> subprocess.CompletedProcess:
        argv = [str(deploy_binary()), "--buffer", str(empty), "--align-model", str(empty)]
        argv += ["--encoder-model", str(empty), "--objects", objects, "--episodes", "1"]
        return subprocess.run(argv, capture_output=True, text=True, timeout=60)

    bad = run(f"can_train_0,{objects_dir.parent / 'bad.json'}")
    assert bad.returncode == 2
    assert 'bad.json: field mass: expected a number, got a string ("0.3")' in bad.stderr
    good = run(f"{objects_dir},can_train_0")
    assert good.returncode == 2 and "unknown object" not in good.stderr
    assert "manifest" in good.stderr  # the next check: the (empty) model directory


# ---------------- rarbot sim decompose: convex collision parts (docs/objects.md) ----------------


def write_tray_obj(
    path: Path, a: float = 0.03, b: float = 0.025, h: float = 0.05, t: float = 0.005
) -> None:
    """An open-top box (a tray) as one closed triangle mesh, outward faces: outer half width a,
    inner half width b, h tall, its cavity's floor at t. Concave: 37.5% of its hull's volume."""
    squares = [(a, 0.0), (a, h), (b, h), (b, t)]  # outer bottom/top, rim's inner edge, floor
    corners = [(-1, -1), (1, -1), (1, 1), (-1, 1)]  # counter-clockwise from above
    v = [(cx * r, cy * r, z) for r, z in squares for cx, cy in corners]
    quads = [(0, 3, 2, 1), (12, 13, 14, 15)]  # outer bottom (down), cavity floor (up)
    for i in range(4):
        j = (i + 1) % 4
        quads += [
            (i, j, 4 + j, 4 + i),
            (4 + i, 4 + j, 8 + j, 8 + i),
            (8 + i, 8 + j, 12 + j, 12 + i),
        ]
    lines = [f"v {x} {y} {z}" for x, y, z in v]
    for q in quads:
        lines += [f"f {q[0] + 1} {q[1] + 1} {q[2] + 1}", f"f {q[0] + 1} {q[2] + 1} {q[3] + 1}"]
    path.write_text("\n".join(lines) + "\n")


def ball_rest_height(spec) -> float:
    """Where an 8 mm ball dropped onto the object's centre from 12 cm comes to rest (its
    centre's height above the table)."""
    spec.mjcf_world = (
        '<body name="probe" pos="0 0 0.12"><freejoint/>'
        '<geom type="sphere" size="0.008" mass="0.01"/></body>'
    )
    world = _core.World(spec)
    world.step(500)  # 1 s
    return float(world.body_pose("probe")[2, 3]) - world.table_height


def test_sim_decompose_gives_a_concave_mesh_convex_collision_parts(tmp_path, capsys):
    import hashlib

    import trimesh

    from rarbot.sim.catalog import resolve_objects
    from rarbot.sim.decompose import SCHEMA

    write_tray_obj(tmp_path / "tray.obj")
    spec_path = write_spec(
        tmp_path / "tray.json",
        name="tray",
        mesh="tray.obj",
        free=False,
        mass=0.3,
        params={"grasp_z": 0.03},
        comment="an open-top box",
    )
    keys = list(json.loads(spec_path.read_text()))
    mesh = trimesh.load(tmp_path / "tray.obj", force="mesh")
    assert mesh.is_watertight and mesh.volume < 0.5 * mesh.convex_hull.volume  # concave
    # Without parts the tray collides as its hull: a ball rests on top of it.
    hull_spec = _core.load_user_object(spec_path)
    assert ball_rest_height(hull_spec) == pytest.approx(0.05 + 0.008, abs=0.003)

    assert cli.main(["sim", "decompose", str(spec_path), "--threshold", "0.2"]) == 0
    out = capsys.readouterr().out
    assert f'{spec_path}: set "collision_parts": "tray.parts"' in out
    assert "convex part(s) in tray.parts/" in out

    # The spec: every key kept in its order, collision_parts added last.
    spec = json.loads(spec_path.read_text())
    assert list(spec) == [*keys, "collision_parts"] and spec["collision_parts"] == "tray.parts"
    assert spec["params"] == {"grasp_z": 0.03} and spec["comment"] == "an open-top box"
    # The manifest and the parts: each convex, together about the mesh's volume.
    parts_dir = tmp_path / "tray.parts"
    manifest = json.loads((parts_dir / "parts.json").read_text())
    assert manifest["schema"] == SCHEMA and manifest["source"] == "tray.obj"
    sha = hashlib.sha256((tmp_path / "tray.obj").read_bytes()).hexdigest()
    assert manifest["source_sha256"] == sha and manifest["threshold"] == 0.2
    parts = manifest["parts"]
    assert len(parts) >= 2
    assert sorted(p.name for p in parts_dir.iterdir()) == sorted(
        ["parts.json"] + [p["file"] for p in parts]
    )
    total = 0.0
    for p in parts:
        part = trimesh.load(parts_dir / p["file"], force="mesh")
        assert part.volume >= 0.95 * part.convex_hull.volume, p["file"]
        assert p["volume"] == pytest.approx(part.volume, rel=1e-3)
        total += part.volume
    assert abs(total - mesh.volume) <= 0.3 * mesh.volume, (total, mesh.volume)

    # It loads in the simulator through the one resolver: the mesh renders without contacts or
    # mass, every part is a colliding geom, and a ball dropped in rests on the tray's floor.
    (loaded,) = resolve_objects([str(spec_path)])
    mjcf = _core.World(loaded).mjcf
    assert mjcf.count('<geom name="object_user_part') == len(parts)
    assert mjcf.count('group="3"') >= len(parts)
    visual = next(line for line in mjcf.splitlines() if 'name="object_user"' in line)
    assert 'contype="0" conaffinity="0" mass="0"' in visual
    assert ball_rest_height(loaded) == pytest.approx(0.005 + 0.008, abs=0.004)


def test_sim_decompose_errors_name_the_spec_and_the_field(tmp_path, capsys):
    (tmp_path / "frag.xml").write_text('<geom type="box" size="0.02 0.02 0.02"/>')
    mjcf = tmp_path / "frag.json"
    mjcf.write_text(json.dumps({"name": "f", "class": "box", "mjcf": "frag.xml"}))
    no_mesh = tmp_path / "none.json"
    no_mesh.write_text(json.dumps({"name": "n", "class": "box"}))
    write_box_obj(tmp_path / "box.obj", 0.025, 0.03, 0.04)
    gone = write_spec(tmp_path / "gone.json", name="g", mesh="gone.obj")
    assert cli.main(["sim", "decompose", str(mjcf), str(no_mesh), str(gone)]) == 2
    err = capsys.readouterr().err
    assert (
        f"decompose: {mjcf}: field mesh: expected a mesh spec (mjcf fragments give their own "
        "geoms)" in err
    )
    assert f"decompose: {no_mesh}: field mesh: missing" in err
    assert f"decompose: {gone}: field mesh: file not found" in err
    assert "collision_parts" not in json.loads(mjcf.read_text())
    # A mesh edited after its decomposition: the loader refuses the stale parts.
    spec = write_spec(tmp_path / "box.json", name="b", collision_parts="box.parts")
    (tmp_path / "box.parts").mkdir()
    (tmp_path / "box.parts" / "parts.json").write_text(
        json.dumps(
            {
                "schema": "rarbot.collision_parts",
                "source": "box.obj",
                "source_sha256": "0" * 64,
                "threshold": 0.05,
                "parts": [{"file": "part_000.obj", "volume": 1.0}],
            }
        )
    )
    write_box_obj(tmp_path / "box.parts" / "part_000.obj", 0.025, 0.03, 0.04)
    with pytest.raises(RuntimeError, match="field collision_parts: .* made from another version"):
        _core.load_user_object(spec)


# A square basin (inner half width 4.5 cm, rim 7 cm), a bottle (neck top 14.6 cm, radius 1.35
# cm: bottle_train_0's cap has 2.3 mm of play on it) and a toaster (slot 12 x 2.4 cm along x, top 16 cm), each an MJCF fragment of boxes and
# cylinders the test writes; the held part of each from a catalog object of the task.
HELD_TASKS = {
    "pour": (
        "mug_train_0",
        '<geom name="floor" type="box" size="0.055 0.055 0.004" pos="0 0 0.004"/>'
        + "".join(
            f'<geom name="wall{i}" type="box" size="{sx} {sy} 0.033" pos="{x} {y} 0.037"/>'
            for i, (sx, sy, x, y) in enumerate(
                [
                    (0.005, 0.055, 0.05, 0),
                    (0.005, 0.055, -0.05, 0),
                    (0.045, 0.005, 0, 0.05),
                    (0.045, 0.005, 0, -0.05),
                ]
            )
        ),  # fmt: skip
        {"rim_z": 0.07, "opening_radius": 0.045, "inner_radius_bottom": 0.045},
    ),
    "close_bottle": (
        "bottle_train_0",
        '<geom name="body" type="cylinder" size="0.032 0.06" pos="0 0 0.06"/>'
        '<geom name="neck" type="cylinder" size="0.0135 0.013" pos="0 0 0.133"/>',
        {"neck_top_z": 0.146, "neck_radius": 0.0135},
    ),
    "insert_bread": (
        "toaster_train_0",
        '<geom name="base" type="box" size="0.09 0.06 0.025" pos="0 0 0.025"/>'
        '<geom name="side_a" type="box" size="0.09 0.024 0.055" pos="0 0.036 0.105"/>'
        '<geom name="side_b" type="box" size="0.09 0.024 0.055" pos="0 -0.036 0.105"/>'
        '<geom name="end_a" type="box" size="0.015 0.012 0.055" pos="0.075 0 0.105"/>'
        '<geom name="end_b" type="box" size="0.015 0.012 0.055" pos="-0.075 0 0.105"/>',
        {"top_z": 0.16, "slot_half_length": 0.06, "slot_half_width": 0.012},
    ),
}


def _held_spec(d: Path, task: str, **extra) -> Path:
    held, fragment, params = HELD_TASKS[task]
    (d / f"{task}.xml").write_text(fragment)
    spec = {"name": f"my_{task}", "class": f"my_{task}_target", "task": task, "held": held}
    spec |= {"mjcf": f"{task}.xml", "params": params} | extra
    path = d / f"{task}.json"
    path.write_text(json.dumps(spec))
    return path


@pytest.mark.parametrize("task", list(HELD_TASKS))
def test_a_held_object_task_from_a_spec_takes_the_catalog_part_and_its_expert_succeeds(
    tmp_path, task
):
    spec = _core.load_user_object(_held_spec(tmp_path, task))
    part = _core.Catalog.procedural(0).get(HELD_TASKS[task][0])
    assert spec.held_body == part.held_body and spec.mjcf_world == part.mjcf_world
    assert (spec.held_in_gripper.to_numpy() == part.held_in_gripper.to_numpy()).all()
    # a bottle and a toaster stand welded, as the catalog's
    assert spec.free_joint == (task == "pour")
    # the catalog's convention: the wrist camera straight above the target's centre
    cam = _core.wrist_camera_position(spec.bottleneck_in_object)
    assert abs(cam[0]) < 1e-9 and abs(cam[1]) < 1e-9
    # The scripted expert performs the task on it, and its replay from a new placement too.
    r = _core.sim_measure_replay(spec, 1)
    assert r["demo_success"], r["demo_detail"]
    assert all(r["success"]), r["detail"]


def test_held_object_errors_name_the_field(tmp_path):
    cases = [
        ({"held": None}, "field held: missing: task pour starts with an object in the gripper"),
        ({"held": "mug_trian_0"}, "did you mean mug_train_0?"),
        ({"held": "can_train_0"}, "catalog object can_train_0 is of task grasp, not pour"),
        ({"params": {"rim_z": 0.07}}, "field params.opening_radius: missing: task pour needs"),
        (
            {"params": {**HELD_TASKS["pour"][2], "particles": 5}},
            "field params.particles: set by the held part (held: mug_train_0)",
        ),
    ]
    for i, (extra, message) in enumerate(cases):
        d = tmp_path / str(i)
        d.mkdir()
        path = _held_spec(d, "pour", **extra)
        if extra.get("held", "") is None:
            raw = json.loads(path.read_text())
            del raw["held"]
            path.write_text(json.dumps(raw))
        with pytest.raises(RuntimeError) as err:
            _core.load_user_object(path)
        assert message in str(err.value) and "pour.json" in str(err.value)
    # a part that does not fit its target is refused, naming the catalog parts that do
    fits = {
        "close_bottle": ({"neck_top_z": 0.146, "neck_radius": 0.012}, "needs params.neck_radius"),
        "insert_bread": (
            {"top_z": 0.16, "slot_half_length": 0.06, "slot_half_width": 0.007},
            "needs params.slot_half_width >= 0.009",
        ),
    }
    for task, (params, message) in fits.items():
        path = _held_spec(tmp_path, task, params=params)
        with pytest.raises(RuntimeError) as err:
            _core.load_user_object(path)
        assert message in str(err.value) and "catalog objects whose part fits: " in str(err.value)
        named = str(err.value).split("whose part fits: ")[1].split(", ")
        # caps of inner radius 15.8, 15.7 and 14.8 mm: only the last within 3 mm of a 12 mm
        # neck; every catalog slice is thicker than a 14 mm slot allows
        assert named == (["bottle_intra_1"] if task == "close_bottle" else ["none"]), named
    grasp = write_spec(tmp_path / "g.json", name="g", held="mug_train_0")
    write_box_obj(tmp_path / "box.obj", 0.025, 0.03, 0.04)
    with pytest.raises(RuntimeError, match="field held: task grasp starts with an empty gripper"):
        _core.load_user_object(grasp)
