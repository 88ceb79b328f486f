"""The demo's own logic: object selection for the protocol and merging per-worker results."""

from rarbot.demo import DemoConfig, _protocol_objects, merge_results


def _episode(obj, split, success, outcome="success"):
    return {"object": obj, "split": split, "task": "grasp", "success": success, "outcome": outcome}


def test_merge_results_counts_every_episode_once():
    a = {
        "format": "rarbot.results",
        "episodes": [
            _episode("a", "train", True),
            _episode("b", "intra", False, "align_max_iterations"),
        ],
        "summary": {},
    }
    b = {
        "format": "rarbot.results",
        "episodes": [_episode("c", "train", False), _episode("d", "intra", True)],
        "summary": {},
    }
    merged = merge_results([a, b])
    assert len(merged["episodes"]) == 4
    assert merged["format"] == "rarbot.results"
    assert merged["summary"]["by_split"]["train"] == {"episodes": 2, "success": 1, "rate": 0.5}
    assert merged["summary"]["by_split"]["intra"] == {"episodes": 2, "success": 1, "rate": 0.5}
    assert merged["summary"]["outcomes"] == {"success": 3, "align_max_iterations": 1}


def test_protocol_objects_are_the_papers_35(tmp_path):
    cfg = DemoConfig(out=tmp_path)
    names = _protocol_objects(cfg)
    assert len(names) == len(set(names)) == 35  # 10 train + 15 intra-class + 10 inter-class
    assert sum("_train_" in n for n in names) == 10
    assert sum("_inter_" in n for n in names) == 10
    intra = [n for n in names if "_intra_" in n]
    classes = [n.split("_intra_")[0] for n in intra]
    assert len(intra) == 15 and len(set(classes)) == 10  # every training class at least once
    cfg.test_objects = "split:all"
    assert len(_protocol_objects(cfg)) == 45  # the whole catalog
    cfg.test_objects = "can_train_0,box_intra_1"
    assert _protocol_objects(cfg) == ["can_train_0", "box_intra_1"]
