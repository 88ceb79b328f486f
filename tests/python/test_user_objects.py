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
