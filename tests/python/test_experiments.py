"""rarbot experiment: configs refused with the file and field named, the engine's resume and seed
rules, and each experiment's report (CSV, figure, Markdown beside the paper) from known rows.
The real tiny runs of every experiment are in test_experiments_tiny.py."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from rarbot.experiments import data_scaling, general_objects, paper, replay_vs_policy
from rarbot.experiments.config import EXPERIMENTS, ExperimentConfig, config_path
from rarbot.experiments.engine import Shard, Variant, _eval_config, pending, read_rows, shards_of
from rarbot.experiments.runner import _check_resumable, note_unfinished, selected

ROOT = Path(__file__).resolve().parents[2]
PNG = b"\x89PNG\r\n\x1a\n"


def test_every_shipped_config_loads_full_and_quick():
    for name in EXPERIMENTS:
        for quick in (False, True):
            cfg = ExperimentConfig.load(ROOT / config_path(name), quick=quick)
            assert cfg.name == name
    # every other shipped config (e.g. retrieval_backbones_offline.yaml) names an experiment
    shipped = {config_path(name).name for name in EXPERIMENTS}
    for path in sorted((ROOT / config_path("general-objects")).parent.glob("*.yaml")):
        if path.name not in shipped:
            assert ExperimentConfig.load(path).name in EXPERIMENTS, path
    quick = ExperimentConfig.load(ROOT / config_path("general-objects"), quick=True)
    full = ExperimentConfig.load(ROOT / config_path("general-objects"))
    assert quick.observations < full.observations and quick.hash() != full.hash()


@pytest.mark.parametrize(
    "text, field",
    [
        ("name: general-objects\nmethods: [rar, dqn]\n", "methods"),
        ("name: general-objects\nepisodes: 0\n", "episodes"),
        ("name: general-objects\ndemos_per_object: []\n", "demos_per_object"),
        ("name: general-objects\nvinn_k: [0]\n", "vinn_k"),
        ("name: fig-9\n", "name"),
        ("name: general-objects\nepisode: 3\n", "unknown field"),
        ("name: general-objects\nquick: 3\n", "quick"),
        ("episodes: 3\n", "name"),
    ],
)
def test_bad_configs_name_the_file_and_field(tmp_path, text, field):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ValueError, match=field) as e:
        ExperimentConfig.load(path)
    assert str(path) in str(e.value)


def _variant(label="rar", objects=("a", "b"), episodes=3, seed=0) -> Variant:
    return Variant(label, "rar", demos=1, seed=seed, buffer="B", objects=objects, episodes=episodes)


def _row(v: Variant, obj: str, success=True, split="train") -> dict:
    return {
        "label": v.label, "method": v.method, "demos": v.demos, "seed": v.seed,
        "trained_task": v.task,
        "object": obj, "split": split, "success": success,
    }  # fmt: skip


def test_pending_skips_only_complete_shards_and_a_cut_line_reruns_its_shard(tmp_path):
    v = _variant()
    shards = shards_of([v])
    assert [(s.object, s.rank) for s in shards] == [("a", 0), ("b", 1)]
    path = tmp_path / "episodes.jsonl"
    lines = [json.dumps(_row(v, "a")) for _ in range(3)] + [json.dumps(_row(v, "b"))] * 2
    path.write_text("\n".join(lines) + '\n{"label": "rar", "dem')  # killed mid-line
    rows = read_rows(path)
    assert len(rows) == 5
    todo = pending(shards, rows)
    assert [s.object for s in todo] == ["b"]  # 2 of its 3 episodes: the whole shard reruns
    other = _variant(seed=1)  # another seed's shards are not satisfied by seed 0's rows
    assert len(pending(shards_of([other]), rows)) == 2


def test_episode_seeds_follow_the_object_rank_not_the_worker():
    from rarbot.eval.protocol import episode_seed

    v = _variant(episodes=4, seed=2)
    first = _eval_config(v, "b", 1)
    # rank 1's first episode is the variant's 5th: episode_seed(1000 + seed, 4)
    assert first.seed == episode_seed(1002, 4)
    assert first.objects == ["b"] and first.episodes == 4
    assert _eval_config(v, "b", 1).seed == first.seed  # same shard anywhere, same seeds
    oracle = _eval_config(Variant("ours", "replay-oracle", 1, 0, "B", objects=("a",)), "a", 0)
    assert oracle.method == "rar" and oracle.goal == "oracle"


def test_a_changed_config_is_refused_before_its_results_mix(tmp_path):
    cfg = ExperimentConfig.from_dict({"name": "general-objects", "episodes": 2}, "a.yaml")
    state = _check_resumable(tmp_path, cfg, force=False)
    (tmp_path / "experiment.json").write_text(json.dumps(state))
    again = ExperimentConfig.from_dict({"name": "general-objects", "episodes": 2, "workers": 7})
    _check_resumable(tmp_path, again, force=False)  # workers do not change the results
    changed = ExperimentConfig.from_dict({"name": "general-objects", "episodes": 3}, "b.yaml")
    with pytest.raises(SystemExit, match="config hash"):
        _check_resumable(tmp_path, changed, force=False)
    (tmp_path / "episodes.jsonl").write_text("{}\n")
    _check_resumable(tmp_path, changed, force=True)
    assert not (tmp_path / "episodes.jsonl").exists()


def _general_rows() -> list[dict]:
    rows = []
    for label, succ in (("rar", [1, 1, 0, 1]), ("bc", [0, 0, 0, 1])):
        v = _variant(label)
        for obj, split, s in zip("abcd", ("train", "train", "intra", "inter"), succ, strict=True):
            rows += [_row(v, obj, bool(s), split)] * 2
    return rows


def test_general_objects_report(tmp_path):
    cfg = ExperimentConfig.from_dict({"name": "general-objects", "episodes": 2})
    paths = general_objects.report(_general_rows(), cfg, tmp_path)
    with open(paths["csv"]) as f:
        entries = list(csv.DictReader(f))
    assert len(entries) == 8  # 2 methods x 4 objects
    rar_a = next(e for e in entries if e["label"] == "rar" and e["object"] == "a")
    assert (rar_a["episodes"], rar_a["successes"], float(rar_a["rate"])) == ("2", "2", 1.0)
    md = paths["report"].read_text()
    assert "| rar | 1.00 [" in md and "| bc | 0.00 [" in md  # training objects: 4/4 vs 0/4
    assert f"{paper.RAR_BY_SPLIT['inter']:.2f}" in md
    assert paths["figure"].read_bytes()[:8] == PNG


def test_data_scaling_report(tmp_path):
    rows = []
    for demos, succ in ((1, [0, 0, 1, 0]), (10, [1, 1, 1, 0])):
        v = Variant("vinn", "vinn", demos, 0, "B", objects=tuple("abcd"), episodes=1)
        rows += [_row(v, o, bool(s)) for o, s in zip("abcd", succ, strict=True)]
    cfg = ExperimentConfig.from_dict({"name": "data-scaling", "demos_per_object": [1, 10]})
    paths = data_scaling.report(rows, cfg, tmp_path)
    md = paths["report"].read_text()
    assert "| vinn | 0.25 [" in md and "| 0.75 [" in md
    assert "10 demo(s) per object" in md
    assert paths["figure"].read_bytes()[:8] == PNG


def test_replay_vs_policy_report_has_the_papers_table_beside(tmp_path):
    rows = []
    for label, task, succ in (
        ("replay-oracle", "grasp_can", [1, 1]),
        ("replay-oracle", "pour", [1, 0]),
        ("bc-guapo-1", "grasp_can", [0, 0]),
        ("bc-guapo-1", "pour", [0, 1]),
    ):
        v = Variant(label, label.split("-1")[0], 1, 0, "B", task=task, objects=("x",), episodes=2)
        rows += [_row(v, "x", bool(s)) for s in succ]
    cfg = ExperimentConfig.from_dict(
        {"name": "replay-vs-policy", "tasks": ["grasp_can", "pour"], "episodes": 2}
    )
    paths = replay_vs_policy.report(rows, cfg, tmp_path)
    md = paths["report"].read_text()
    # per task 1.0 and 0.5: mean 0.75, population std over tasks 0.25, as the paper's column
    assert "| replay-oracle | 1.00 | 0.50 | 0.75 ± 0.25 |" in md
    assert "| paper: replay-oracle | 0.8 | 0.9 | 0.73 ± 0.12 |" in md
    assert "| bc-guapo-1 | 0.00 | 0.50 | 0.25 ± 0.25 |" in md
    assert paths["figure"].read_bytes()[:8] == PNG


def test_table_one_tasks_map_to_catalog_classes_with_unseen_objects():
    for task in paper.TABLE_I_TASKS:
        train, test = replay_vs_policy.task_objects(task)
        assert "_train_" in train and "_intra_" in test
        assert train.split("_train_")[0] == test.split("_intra_")[0]


def test_shard_keys_distinguish_every_variant_field_that_changes_results():
    a, b = _variant(), _variant(seed=1)
    assert Shard(a, "a", 0).key() != Shard(b, "a", 0).key()


def test_replay_vs_policy_in_isolation_or_over_every_task(monkeypatch):
    seen = []

    def fake_variants(cfg, art, train, test, demos, seed, methods, task=""):
        seen.append((task, tuple(train), tuple(test), demos, tuple(methods)))
        return [Variant(m, m, demos, seed, "B", task=task, objects=tuple(test)) for m in methods]

    monkeypatch.setattr(replay_vs_policy, "method_variants", fake_variants)
    fields = {
        "name": "replay-vs-policy",
        "tasks": ["grasp_can", "pour"],
        "demos_per_object": [1, 10],
    }
    fields["methods"] = ["replay-oracle", "bc-guapo"]
    variants = replay_vs_policy.plan(ExperimentConfig.from_dict(fields), art=None)
    assert {v.label for v in variants} == {"replay-oracle", "bc-guapo-1", "bc-guapo-10"}
    # replay learns from one demonstration only; each task's memory is its training object
    assert ("grasp_can", ("can_train_0",), ("can_intra_0",), 10, ("bc-guapo",)) in seen
    assert all(
        train == (task_train,)
        for (_, train, *_), task_train in zip(
            seen, ["can_train_0"] * 2 + ["bowl_train_0"] * 2, strict=True
        )
    )
    seen.clear()
    replay_vs_policy.plan(ExperimentConfig.from_dict(fields | {"isolation": False}), art=None)
    assert {train for _, train, *_ in seen} == {("can_train_0", "bowl_train_0")}
    with pytest.raises(ValueError, match="isolation"):
        ExperimentConfig.from_dict(fields | {"isolation": "yes"})


def test_only_selects_variants_by_label_and_a_partial_report_says_what_is_missing(tmp_path):
    shards = shards_of([_variant("rar"), _variant("vinn (k=5)"), _variant("bc")])
    picked = selected(shards, ["bc", "vinn (k=5)"])  # in the order asked, the missing first
    assert [(s.variant.label, s.object) for s in picked] == [
        ("bc", "a"), ("bc", "b"), ("vinn (k=5)", "a"), ("vinn (k=5)", "b"),
    ]  # fmt: skip
    assert selected(shards, None) == shards
    with pytest.raises(SystemExit, match=r"unknown variant\(s\) \['vinn'\].*'vinn \(k=5\)'"):
        selected(shards, ["vinn"])
    report = tmp_path / "report.md"
    report.write_text("# table\n")
    rows = [_row(shards[0].variant, o) for o in "ab" for _ in range(3)]  # rar complete
    note_unfinished(report, pending(shards, rows))
    text = report.read_text()
    assert "Partial run" in text and "vinn (k=5) (2 object(s))" in text and "bc (2" in text
    assert "rar (" not in text
    done = tmp_path / "done.md"
    done.write_text("# table\n")
    note_unfinished(done, [])
    assert done.read_text() == "# table\n"
