"""The catalog, collection and replay from Python (rarbot._core sim content bindings)."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from rarbot import _core, cli
from rarbot.sim.catalog import catalog_objects, object_views

if not hasattr(_core, "sim_collect_object_to_buffer"):
    pytest.skip("rarbot._core was built without the simulator", allow_module_level=True)


def test_catalog_splits_and_lookup_errors():
    objs = catalog_objects()
    assert len(objs) == 45
    assert {o.split for o in objs} == {"train", "intra", "inter"}
    assert len(catalog_objects(split="train")) == 10
    with pytest.raises(IndexError, match="mug_train_0"):
        _core.Catalog.procedural(0).get("mug_trian_0")


def test_object_views_are_images_that_differ():
    spec = _core.Catalog.procedural(0).get("can_train_0")
    wrist, third = object_views(spec, 0)
    assert wrist.dtype == np.uint8 and wrist.shape == (128, 128, 3)
    assert third.ndim == 3 and third.shape[2] == 3
    assert wrist.std() > 5  # not a blank picture


def test_collect_verb_writes_a_buffer(tmp_path, capsys):
    out = tmp_path / "buf"
    rc = cli.main(["collect", "--out", str(out), "--objects", "can_train_0", "--observations", "4"])
    assert rc == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert (
        len(manifest["demos"] if isinstance(manifest, dict) and "demos" in manifest else manifest)
        == 1
    )
    files = sorted(out.glob("demo_*.h5"))
    assert len(files) == 1
    with h5py.File(files[0], "r") as f:
        assert f["observations/rgb"].shape == (4, 128, 128, 3)
        assert f["observations/label"].shape == (4, 4)
        assert f["trajectory/twist"].shape[1] == 6
    assert "obs/s" in capsys.readouterr().out


def test_collection_records_the_catalog_seed(tmp_path):
    # Under another seed "can_train_0" is another can: the seed goes with each demonstration.
    assert _core.Catalog.procedural(5).get("can_train_0").catalog_seed == 5
    out = tmp_path / "buf"
    args = ["collect", "--out", str(out), "--objects", "can_train_0", "--observations", "4"]
    assert cli.main([*args, "--catalog-seed", "5"]) == 0
    (file,) = sorted(out.glob("demo_*.h5"))
    with h5py.File(file, "r") as f:
        attrs = json.loads(f.attrs["attributes_json"])
    assert attrs["catalog_seed"] == 5


def test_replay_from_new_poses_succeeds():
    spec = _core.Catalog.procedural(0).get("box_train_0")
    r = _core.sim_measure_replay(spec, 2)
    assert r["demo_success"], r["demo_detail"]
    assert all(r["success"]), r["detail"]


def test_collect_rejects_bad_arguments(tmp_path):
    spec = _core.Catalog.procedural(0).get("can_train_0")
    with pytest.raises(ValueError, match="observations"):
        _core.sim_collect_object_to_buffer(spec, str(tmp_path / "b"), 0)
    assert cli.main(["collect", "--out", str(tmp_path / "b"), "--objects", "no_such_thing"]) == 2


@pytest.mark.slow
def test_contact_sheet(tmp_path):
    from rarbot.sim.catalog import contact_sheet

    path = contact_sheet(tmp_path / "catalog.png", progress=False)
    assert path.stat().st_size > 50_000
