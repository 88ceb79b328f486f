"""`rarbot collect` in the simulator records the approach from the episode's start pose and, with
--demos-per-object N, N demonstrations per object from N placements."""

from __future__ import annotations

from rarbot.buffer import MemoryBuffer


def test_collect_demos_per_object_with_the_approach(tmp_path):
    from rarbot.cli import main as cli_main

    out = tmp_path / "buf"
    args = ["collect", "--out", str(out), "--objects", "can_train_0", "--observations", "2"]
    assert cli_main([*args, "--demos-per-object", "2"]) == 0
    b = MemoryBuffer.open(out)
    assert b.names() == ["demo_00000", "demo_00001"]
    d0, d1 = b.load("demo_00000"), b.load("demo_00001")
    assert d0.object_id == d1.object_id == "can_train_0"
    assert [d0.attributes["placement_index"], d1.attributes["placement_index"]] == [0, 1]
    assert d0.attributes["seed"] == 0 and d1.attributes["seed"] != 0
    assert d0.attributes["placement"] != d1.attributes["placement"]
    for d in (d0, d1):
        assert d.has_frames and d.has_approach
        assert d.approach_rgb.shape[0] == d.attributes["approach_steps"] > 20
    frames = b.load_frames("demo_00000")
    assert frames.approach_steps == d0.num_approach_steps
    assert frames.rgb.shape[0] == d0.num_approach_steps + d0.num_steps
    # --no-frames drops both; --demos-per-object 0 is refused.
    assert cli_main([*args, "--no-frames"]) == 0
    d2 = MemoryBuffer.open(out).load("demo_00002")
    assert not d2.has_frames and not d2.has_approach
    assert cli_main([*args, "--demos-per-object", "0"]) == 2
