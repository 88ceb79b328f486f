"""rarbot eval across workers and resumed (issue 22): the objects are shards run in this
process, in a local pool or on a local Ray; the records and rows are those of one process, and a
rerun into the same records resumes from the objects already there, refusing another run's."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from deploy_artefacts import make_deploy_artefacts
from rarbot import _core
from rarbot.cli import main as rarbot_main
from rarbot.eval.protocol import EvalConfig, make_episode_runner, run_protocol
from rarbot.eval.resume import run_file

EPISODES = 2


@pytest.fixture(scope="module")
def artefacts(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("shards")
    make_deploy_artefacts(out, 128, "x")
    return out


def objects() -> list[str]:
    return [o.name for o in _core.Catalog.procedural(0).split("train")[:3]]


def config(art: Path, **kw) -> EvalConfig:
    cfg = EvalConfig(
        art / "buffer", art / "align", art / "encoder", objects=objects(), episodes=EPISODES, **kw
    )
    cfg.runtime.align.max_iterations = 2
    cfg.runtime.intra_op_threads = 1
    return cfg


def records(path: Path) -> list[dict]:
    out = [json.loads(line) for line in path.read_text().splitlines()]
    for r in out:  # wall-clock times differ between runs; everything else must not
        for k in ("align_s", "replay_s"):
            r.pop(k)
        for it in r["iterations"]:
            it.pop("timings_ms")
    return sorted(out, key=lambda r: r["episode"])


@pytest.fixture(scope="module")
def in_process(artefacts, tmp_path_factory) -> tuple[list[dict], Path]:
    path = tmp_path_factory.mktemp("here") / "episodes.jsonl"
    return run_protocol(config(artefacts), records_path=path, progress=False), path


@pytest.mark.slow
def test_local_ray_with_two_workers_gives_the_same_records_as_one_process(
    artefacts, in_process, tmp_path
):
    rows, here = in_process
    assert [r["episode"] for r in rows] == list(range(3 * EPISODES))
    assert len({r["seed"] for r in rows}) == 3 * EPISODES
    out = tmp_path / "ray"
    argv = ["eval", "--buffer", str(artefacts / "buffer"), "--align-model"]
    argv += [str(artefacts / "align"), "--encoder-model", str(artefacts / "encoder")]
    argv += ["--objects", *objects(), "--episodes", str(EPISODES), "--out", str(out)]
    argv += ["--workers", "2", "--ray"]
    # the CLI has no --max-iterations: its episodes run the default 30 iterations, so compare
    # the library path with the same settings on Ray too
    cfg = config(artefacts)
    ray_rows = run_protocol(
        cfg, records_path=out / "lib.jsonl", progress=False, workers=2, ray_address=""
    )
    assert ray_rows == rows
    assert records(out / "lib.jsonl") == records(here)
    # the verb: its flags reach the same path, and the tables are written
    assert rarbot_main(argv) == 0
    cli = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert sorted(r["episode"] for r in cli) == list(range(3 * EPISODES))
    assert [r["seed"] for r in sorted(cli, key=lambda r: r["episode"])] == [r["seed"] for r in rows]
    assert (out / "objects.csv").exists()


@pytest.mark.slow
def test_a_rerun_resumes_from_the_objects_recorded(artefacts, in_process, tmp_path):
    rows, here = in_process
    path = tmp_path / "episodes.jsonl"
    lines = here.read_text().splitlines()
    # killed during the second object: its first episode and half a line are on disk
    path.write_text("\n".join(lines[: EPISODES + 1]) + "\n" + lines[EPISODES + 1][:40])
    run_file(path).write_text(run_file(here).read_text())
    run, goal_of = make_episode_runner(config(artefacts))
    ran = []

    def counting(robot, index, seed, spec):
        ran.append(index)
        return run(robot, index, seed, spec)

    again = run_protocol(
        config(artefacts),
        records_path=path,
        progress=False,
        runner=(counting, goal_of),
        resume=True,
    )
    assert ran == list(range(EPISODES, 3 * EPISODES))  # the first object is not run again
    assert again == rows
    assert records(path) == records(here)
    # everything recorded: nothing runs
    ran.clear()
    assert (
        run_protocol(
            config(artefacts),
            records_path=path,
            progress=False,
            runner=(counting, goal_of),
            resume=True,
        )
        == rows
    )
    assert ran == []


def test_a_rerun_of_another_configuration_is_refused_naming_the_field(artefacts, tmp_path):
    path = tmp_path / "episodes.jsonl"
    cfg = config(artefacts)
    from rarbot.eval import resume

    resume.start(cfg, path, [None] * 3, resume=True)  # a fresh run: the description written
    path.write_text('{"episode": 0}\n')
    other = config(artefacts, seed=7)
    with pytest.raises(ValueError, match=r"episodes.run.json: field 'config.seed': .* 0, .* 7"):
        run_protocol(other, records_path=path, progress=False, resume=True)
    state = config(artefacts)
    state.runtime.align.state.filter = "off"
    with pytest.raises(ValueError, match=r"field 'config.runtime.align.state.filter'"):
        run_protocol(state, records_path=path, progress=False, resume=True)
    # how it runs is not what it runs: threads may differ
    threads = config(artefacts)
    threads.runtime.intra_op_threads = 2
    assert resume.describe(threads) == resume.describe(cfg)
    # a records file that no run description vouches for
    run_file(path).unlink()
    with pytest.raises(ValueError, match=r"episodes.jsonl: holds episodes but no episodes.run"):
        run_protocol(cfg, records_path=path, progress=False, resume=True)
    assert path.read_text() == '{"episode": 0}\n'  # lost nothing


def test_a_record_of_another_run_in_the_file_is_refused(artefacts, in_process, tmp_path):
    _, here = in_process
    path = tmp_path / "episodes.jsonl"
    first = json.loads(here.read_text().splitlines()[0])
    first["seed"] += 1
    path.write_text(json.dumps(first) + "\n")
    run_file(path).write_text(run_file(here).read_text())
    with pytest.raises(ValueError, match=r"episodes.jsonl:1: field 'seed' = \d+: expected"):
        run_protocol(config(artefacts), records_path=path, progress=False, resume=True)
