"""rarbot eval: the protocol on the simulator through the C++ runtime (tiny: one object, one
episode with the test models, which never converge on sim images: the run must end in
align_max_iterations with the records the runtime writes for it) and the result tables /
Fig. 6-style chart from known rows."""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import pytest

from deploy_artefacts import make_deploy_artefacts
from rarbot import _core
from rarbot.eval.protocol import EvalConfig, episode_seed, oracle_goal, run_protocol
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


def test_episode_seed_is_the_runtimes_formula():
    """One formula for rarbot-deploy and the protocol: the C++ EpisodeSeed, modulo 2^64."""
    assert episode_seed(1000, 3) == _core.episode_seed(1000, 3) == 1000 + 3 * 1000003
    assert [episode_seed(5, k) for k in range(3)] == [5, 1000008, 2000011]
    assert episode_seed(2**64 - 1, 1) == 1000002  # unsigned 64-bit, as World.reset takes it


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


# ---- every method, one tiny episode each (issue 17): shared artefacts, 5 policy steps ----


@pytest.fixture(scope="module")
def artefacts(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("methods")
    make_deploy_artefacts(out, 128, "x", frames=True)
    return out


def first_train_object() -> str:
    return _core.Catalog.procedural(0).split("train")[0].name


def tiny(artefacts: Path, **kw) -> EvalConfig:
    cfg = EvalConfig(
        artefacts / "buffer", objects=[first_train_object()], episodes=1, settle_s=0.1, **kw
    )
    cfg.runtime.align.max_iterations = 3
    cfg.max_policy_steps = 5
    return cfg


def test_config_names_what_each_method_needs_and_refuses():
    b, a, e, p = Path("b"), Path("a"), Path("e"), Path("p")
    for kw, match in (
        (dict(align_model=a), "EvalConfig.encoder_model: method 'rar' needs one"),
        (dict(align_model=a, encoder_model=e, policy_model=p), "policy_model = p: method 'rar'"),
        (dict(method="vinn", encoder_model=e, align_model=a), "align_model = a: method 'vinn'"),
        (dict(method="bc", encoder_model=e, policy_model=p), "encoder_model = e: method 'bc'"),
        (dict(method="bc-guapo", align_model=a), "policy_model: method 'bc-guapo' needs one"),
        (dict(method="bc", policy_model=p, goal="oracle"), "goal = 'oracle': method 'bc'"),
        (dict(method="dagger", policy_model=p), "EvalConfig.method: expected one of"),
        (dict(align_model=a, encoder_model=e, goal="given"), "EvalConfig.goal: expected"),
    ):
        with pytest.raises(ValueError, match=re.escape(match)):
            EvalConfig(b, **kw).validate()
    EvalConfig(b, method="bc-guapo", align_model=a, policy_model=p).validate()  # no encoder
    EvalConfig(b, method="bc-guapo", align_model=a, encoder_model=e, policy_model=p).validate()


def test_oracle_goal_rule():
    class Spec:
        def __init__(self, name, task):
            self.name, self.task = name, task

    demos = [
        {"name": "demo_00000", "object": "mug_1", "task": "grasp"},
        {"name": "demo_00001", "object": "can_0", "task": "grasp"},
        {"name": "demo_00002", "object": "cup_0", "task": "pour"},
    ]
    assert oracle_goal(Spec("can_0", "grasp"), demos) == "demo_00001"  # its own demo
    assert oracle_goal(Spec("can_9", "grasp"), demos) == "demo_00000"  # the task's first
    assert oracle_goal(Spec("cup_3", "pour"), demos) == "demo_00002"
    with pytest.raises(ValueError, match="no demo of it nor of its task 'unscrew'"):
        oracle_goal(Spec("bottle_0", "unscrew"), demos)


def test_rar_with_the_oracle_goal_retrieves_nothing(artefacts):
    cfg = tiny(artefacts, align_model=artefacts / "align", encoder_model=artefacts / "encoder")
    cfg.goal = "oracle"  # the memory's one demo is of object "x": the task's first demo
    rows = run_protocol(cfg, records_path=artefacts / "oracle.jsonl", progress=False)
    (row,) = rows
    assert (row["method"], row["goal"]) == ("rar", "oracle")
    assert row["outcome"] == "align_max_iterations" and row["iterations"] == 3
    record = json.loads((artefacts / "oracle.jsonl").read_text())
    assert record["extra"]["goal"] == "oracle"
    # no retrieval: similarity 0 (retrieval scores this demo 1.0, test_protocol_one_sim_episode)
    assert [it["similarity"] for it in record["iterations"]] == [0.0, 0.0, 0.0]
    assert all(it["demo"] == 0 for it in record["iterations"])
    assert all(it["timings_ms"]["retrieve"] == 0.0 for it in record["iterations"])


def check_policy_row(row: dict, method: str, steps: int = 5) -> None:
    assert row["method"] == method and row["policy_steps"] == steps
    assert row["outcome"] == "success"  # ran its course; the task itself is not done
    assert row["success"] is False and row["task_detail"]


def test_bc_runs_the_policy_closed_loop(artefacts):
    cfg = tiny(artefacts, method="bc", policy_model=artefacts / "policy_bc")
    rows = run_protocol(cfg, records_path=artefacts / "bc.jsonl", progress=False)
    check_policy_row(rows[0], "bc")
    assert rows[0]["iterations"] == 0 and rows[0]["goal"] == ""
    record = json.loads((artefacts / "bc.jsonl").read_text())
    assert record["method"] == "bc" and record["replay_steps"] == 5
    # make_test_models.py's Descend: v_z 0.01 m/s, gripper open, every step
    assert [s["twist"][2] for s in record["policy_steps"]] == pytest.approx([0.01] * 5)
    # a bc-guapo export is not a bc policy
    wrong = tiny(artefacts, method="bc", policy_model=artefacts / "policy_guapo")
    with pytest.raises(ValueError, match=r"manifest.json: field 'policy.method': expected 'bc'"):
        run_protocol(wrong, progress=False)


def test_vinn_follows_the_nearest_frames(artefacts):
    cfg = tiny(artefacts, method="vinn", encoder_model=artefacts / "encoder", vinn_k=2)
    rows = run_protocol(cfg, records_path=artefacts / "vinn.jsonl", progress=False)
    check_policy_row(rows[0], "vinn")
    assert rows[0]["retrieved"] == "x"  # the nearest frame's demo
    record = json.loads((artefacts / "vinn.jsonl").read_text())
    assert record["method"] == "vinn"
    assert all(s["demo"] == 0 for s in record["policy_steps"])


def test_bc_guapo_aligns_without_a_goal_then_runs_the_policy(artefacts):
    cfg = tiny(
        artefacts,
        method="bc-guapo",
        align_model=artefacts / "align_still",
        policy_model=artefacts / "policy_guapo",
    )
    rows = run_protocol(cfg, records_path=artefacts / "guapo.jsonl", progress=False)
    check_policy_row(rows[0], "bc-guapo")
    # align_still predicts 0: aligned at the first iteration, nothing retrieved
    assert rows[0]["iterations"] == 1 and rows[0]["goal"] == "none"
    record = json.loads((artefacts / "guapo.jsonl").read_text())
    assert record["method"] == "bc-guapo" and record["aligned"] is True
    assert record["retrieved"]["demo"] == -1 and record["replay_steps"] == 5
    # a goal-conditioned aligner is refused for bc-guapo, a non-goal one for rar
    goal_aligner = tiny(
        artefacts,
        method="bc-guapo",
        align_model=artefacts / "align",
        encoder_model=artefacts / "encoder",
        policy_model=artefacts / "policy_guapo",
    )
    with pytest.raises(ValueError, match=r"align/manifest.json: field 'goal_conditioned': true"):
        run_protocol(goal_aligner, progress=False)
    no_goal = tiny(
        artefacts, align_model=artefacts / "align_still", encoder_model=artefacts / "encoder"
    )
    with pytest.raises(
        ValueError, match=r"align_still/manifest.json: field 'goal_conditioned': false"
    ):
        run_protocol(no_goal, progress=False)
