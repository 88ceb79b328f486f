"""rarbot.eval.retrieval_summary: per split, how often retrieval picked the episode's task and
its object's class (the counts docs/retrieval.md and docs/results.md report)."""

from __future__ import annotations

import json

import pytest

from rarbot.eval.retrieval_summary import demo_labels, markdown, read_records, summarise

LABELS = {
    "demo_00000": {"task": "grasp", "object_class": "can", "object_id": "can_train_0"},
    "demo_00001": {"task": "pour", "object_class": "mug", "object_id": "mug_train_0"},
    "demo_00002": {"task": "unscrew", "object_class": "screwbottle", "object_id": "sb_train_0"},
}
CLASSES = {"can_intra_0": "can", "mug_intra_0": "mug", "jar_inter_0": "jar"}


def record(obj, split, task, demo, success, goal="retrieved", state=None, aligned=True):
    extra = {"goal": goal, "split": split, "task": task, "task_success": success}
    if state is not None:
        extra["retrieval_state"] = state
    return {
        "object": obj,
        "success": True,
        "aligned": aligned,
        "retrieved": {"name": demo},
        "extra": extra,
    }


def test_counts_the_right_task_and_class_per_split_and_skips_episodes_without_retrieval():
    records = [
        record("can_intra_0", "intra", "grasp", "demo_00000", True),
        record("mug_intra_0", "intra", "pour", "demo_00002", False, state={"demos": 1, "of": 3}),
        record("mug_intra_0", "intra", "pour", "demo_00001", True, state={"demos": 3, "of": 3}),
        record("jar_inter_0", "inter", "grasp", "demo_00000", False),
        record("soup_can", "inter", "grasp", "demo_00000", True),  # a user object: no class
        record("can_intra_0", "intra", "grasp", "demo_00000", True, goal="oracle"),
    ]
    rows = {r["split"]: r for r in summarise(records, LABELS, CLASSES)}
    assert list(rows) == ["intra", "inter"]
    assert rows["intra"] == {
        "split": "intra",
        "episodes": 3,
        "successes": 2,  # the task's verdict, not the runtime's outcome
        "same_task": 2,
        "same_class": 2,
        "filtered": 1,
    }
    assert (rows["inter"]["episodes"], rows["inter"]["same_task"]) == (2, 2)
    assert rows["inter"]["same_class"] == 0
    assert "| intra | 3 | 0.67 | 2/3 | 2/3 |" in markdown(list(rows.values()))


def test_bad_files_are_named(tmp_path):
    (tmp_path / "manifest.json").write_text("{}")
    with pytest.raises(ValueError, match="manifest.json: expected a rarbot buffer manifest"):
        demo_labels(tmp_path)
    bad = tmp_path / "episodes.jsonl"
    bad.write_text(json.dumps({"a": 1}) + "\nnot json\n")
    with pytest.raises(ValueError, match="episodes.jsonl:2: not a JSON episode record"):
        read_records(bad)


def test_by_height_bands_the_unseen_right_task_episodes_by_the_height_difference():
    from rarbot.eval.retrieval_summary import by_height, catalog_heights, height_markdown

    labels = {**LABELS, "demo_00003": {"task": "grasp", "object_class": "cup", "object_id": "c0"}}
    heights = {"can_train_0": 0.30, "c0": 0.23, "can_intra_0": 0.29, "jar_inter_0": 0.20}
    heights |= {"mug_intra_0": 0.30, "mug_train_0": 0.36}
    records = [
        record("can_intra_0", "intra", "grasp", "demo_00000", True),  # 1 cm
        record("can_intra_0", "intra", "grasp", "demo_00003", True),  # 6 cm: the top band
        record("jar_inter_0", "inter", "grasp", "demo_00000", False),  # 10 cm
        record("jar_inter_0", "inter", "grasp", "demo_00002", False),  # another task: out
        record("mug_intra_0", "intra", "pour", "demo_00001", False),  # 6 cm, pour
        record("can_train_0", "train", "grasp", "demo_00000", True),  # training: out
        record("soup_can", "inter", "grasp", "demo_00000", True),  # not in the catalog: out
    ]
    rows = by_height(records, labels, heights)
    assert [(r["band"], r["episodes"], r["successes"]) for r in rows] == [
        ("under 2 cm", 1, 1),
        ("2-5 cm", 0, 0),
        ("5 cm or more", 3, 1),
    ]
    grasp = by_height(records, labels, heights, task="grasp")
    assert [r["episodes"] for r in grasp] == [1, 0, 2]
    assert "| 2-5 cm | 0 | - |" in height_markdown(grasp)
    real = catalog_heights(0)
    assert 0.1 < real["can_train_0"] < 0.6 and len(real) >= 35


def test_causes_counts_each_failure_once_under_the_first_cause_that_explains_it(tmp_path, capsys):
    from rarbot.eval.retrieval_summary import causes, causes_markdown, main

    records = [
        record("can_intra_0", "intra", "grasp", "demo_00000", True),
        # another task, although it also did not converge: counted as another task only
        record("mug_intra_0", "intra", "pour", "demo_00002", False, aligned=False),
        record("mug_intra_0", "intra", "pour", "demo_00001", False, aligned=False),
        record("mug_intra_0", "intra", "pour", "demo_00001", False),
        record("can_train_0", "train", "grasp", "demo_00000", False),
        record("jar_inter_0", "inter", "grasp", "demo_00000", False, goal="oracle"),  # out
    ]
    rows = {r["split"]: r for r in causes(records, LABELS)}
    assert list(rows) == ["train", "intra"]
    assert rows["intra"] == {
        "split": "intra",
        "episodes": 4,
        "failures": 3,
        "another_task": 1,
        "not_converged": 1,
        "replay_failed": 1,
    }
    assert (rows["train"]["failures"], rows["train"]["replay_failed"]) == (1, 1)
    assert "| intra | 4 | 3 | 1 | 1 | 1 |" in causes_markdown(list(rows.values()))

    (tmp_path / "manifest.json").write_text(
        json.dumps({"demos": [{"name": k, **v} for k, v in LABELS.items()]})
    )
    episodes = tmp_path / "episodes.jsonl"
    episodes.write_text("".join(json.dumps(r) + "\n" for r in records))
    assert main(["--records", str(episodes), "--buffer", str(tmp_path), "--causes"]) == 0
    assert "| intra | 4 | 3 | 1 | 1 | 1 |" in capsys.readouterr().out
