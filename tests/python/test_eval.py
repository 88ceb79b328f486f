"""rarbot eval: the protocol on the simulator through the C++ runtime (tiny: one object, one
episode with the test models, which never converge on sim images: the run must end in
align_max_iterations with the records the runtime writes for it) and the result tables /
Fig. 6-style chart from known rows."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from deploy_artefacts import make_deploy_artefacts
from rarbot import _core
from rarbot.eval.protocol import EvalConfig, run_protocol
from rarbot.eval.report import per_group, per_object, plot_success, write_tables
from test_deploy import check_servo_iterations

ROOT = Path(__file__).resolve().parents[2]


def rows_fixture() -> list[dict]:
    rows = []
    for obj, split, task, succ in (
        ("a", "train", "grasp", [1, 1, 0, 1]),
        ("b", "train", "pour", [0, 0, 0, 1]),
        ("c", "intra", "grasp", [1, 0, 0, 0]),
        ("d", "inter", "unscrew", [1, 1, 1, 1]),
    ):
        rows += [{"object": obj, "split": split, "task": task, "success": bool(s)} for s in succ]
    return rows


def test_tables_and_chart(tmp_path):
    rows = rows_fixture()
    objs = per_object(rows)
    assert [o["object"] for o in objs] == ["a", "b", "c", "d"]
    assert [o["success_rate"] for o in objs] == [0.75, 0.25, 0.25, 1.0]
    assert per_group(rows, "split") == {"train": 0.5, "intra": 0.25, "inter": 1.0}
    paths = write_tables(rows, tmp_path)
    with open(paths["objects_csv"]) as f:
        assert len(list(csv.DictReader(f))) == 4
    assert "| intra-class | 25.0% |" in paths["markdown"].read_text()
    png = plot_success(rows, tmp_path / "chart.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_config_validation():
    with pytest.raises(ValueError, match="split"):
        EvalConfig(Path("b"), Path("a"), Path("e"), split="val").validate()
    with pytest.raises(ValueError, match="episodes"):
        EvalConfig(Path("b"), Path("a"), Path("e"), episodes=0).validate()


def test_protocol_refuses_a_buffer_collected_on_another_catalog_seed(tmp_path):
    make_deploy_artefacts(tmp_path, 128, "x", catalog_seed=3)
    obj = _core.Catalog.procedural(0).split("train")[0]
    paths = (tmp_path / "buffer", tmp_path / "align", tmp_path / "encoder")
    cfg = EvalConfig(*paths, objects=[obj.name], episodes=1)  # catalog_seed 0
    with pytest.raises(
        ValueError,
        match=r"demo_00000 \(x\): collected on catalog seed 3, deployed with --catalog-seed 0",
    ):
        run_protocol(cfg, progress=False)
    from rarbot.runtime import load_runtime

    load_runtime(*paths).check_catalog_seed(3)  # the buffer's own seed passes


@pytest.mark.slow
def test_protocol_one_sim_episode(tmp_path):
    make_deploy_artefacts(tmp_path, 128, "x")
    obj = _core.Catalog.procedural(0).split("train")[0]
    cfg = EvalConfig(
        tmp_path / "buffer",
        tmp_path / "align",
        tmp_path / "encoder",
        objects=[obj.name],
        episodes=1,
    )
    cfg.runtime.align.max_iterations = 3
    rows = run_protocol(cfg, records_path=tmp_path / "episodes.jsonl", progress=False)
    assert len(rows) == 1
    row = rows[0]
    assert (row["object"], row["split"], row["episode"]) == (obj.name, "train", 0)
    assert row["outcome"] == "align_max_iterations" and row["iterations"] == 3
    assert row["success"] is False and "max_iterations = 3" in row["reason"]
    assert row["retrieved"] == "x" and row["similarity"] == pytest.approx(1.0, abs=1e-5)
    assert row["task"] == obj.task and row["task_detail"].startswith("lift ")
    lines = (tmp_path / "episodes.jsonl").read_text().splitlines()
    assert len(lines) == 1
    record = json.loads(lines[0])
    assert record["format"] == "rarbot.episode" and record["object"] == obj.name
    assert record["outcome"] == row["outcome"] and record["seed"] == row["seed"]
    assert record["retrieved"]["object"] == "x" and record["retrieved"]["demo"] == 0
    assert record["aligned"] is False and record["replay_steps"] == 0
    assert record["extra"]["task_success"] is False
    assert record["extra"]["task_detail"] == row["task_detail"]
    check_servo_iterations(record["iterations"], 3)
    assert record["align_robot_s"] > 0
