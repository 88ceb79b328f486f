"""rarbot deploy (python/rarbot/runtime/cli_deploy.py): every --method on the in-process
simulator, one tiny episode each, run by rarbot.eval.protocol.make_episode_runner (the stand-in
models of make_test_models.py), and the refusals that name the flag."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from deploy_artefacts import make_deploy_artefacts
from rarbot import _core
from rarbot.cli import main
from rarbot.eval.protocol import episode_seed


@pytest.fixture(scope="module")
def artefacts(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("cli_deploy")
    make_deploy_artefacts(out, 128, "x", frames=True)
    return out


MODEL_FLAGS = ("--align-model", "--encoder-model", "--policy-model")


def deploy(artefacts: Path, tmp_path: Path, *flags: str) -> tuple[int, dict, list[dict]]:
    """rarbot deploy on the simulator; a model flag's value names a directory of `artefacts`."""
    flags = tuple(
        str(artefacts / f) if i and flags[i - 1] in MODEL_FLAGS else f for i, f in enumerate(flags)
    )
    obj = _core.Catalog.procedural(0).split("train")[0].name
    out, records = tmp_path / "results.json", tmp_path / "episodes.jsonl"
    argv = ["deploy", "--robot", "sim", "--object", obj, "--buffer", str(artefacts / "buffer")]
    argv += ["--episodes", "1", "--seed", "3", "--settle", "0.1", "--max-iterations", "2"]
    argv += ["--max-steps", "4", "--out", str(out), "--records", str(records), *flags]
    rc = main(argv)
    if rc != 0:
        return rc, {}, []
    lines = [json.loads(x) for x in records.read_text().splitlines()]
    return rc, json.loads(out.read_text()), lines


@pytest.mark.parametrize(
    "method, flags, iterations, steps",
    [
        ("rar", ["--align-model", "align", "--encoder-model", "encoder"], 2, 0),
        ("vinn", ["--encoder-model", "encoder", "--k", "2"], 0, 4),
        ("bc", ["--policy-model", "policy_bc"], 0, 4),
        ("bc-guapo", ["--align-model", "align_still", "--policy-model", "policy_guapo"], 1, 4),
    ],
)
def test_deploy_runs_each_method(artefacts, tmp_path, method, flags, iterations, steps):
    rc, doc, records = deploy(artefacts, tmp_path, "--method", method, *flags)
    assert rc == 0
    assert doc["method"] == method and doc["success_rate"] == 0.0
    (row,) = doc["episodes"]
    (record,) = records
    assert record["method"] == method and record["seed"] == row["seed"] == episode_seed(3, 0)
    assert (row["iterations"], row["policy_steps"]) == (iterations, steps)
    assert len(record["iterations"]) == iterations and len(record["policy_steps"]) == steps
    if method == "rar":  # the stand-ins never converge on sim images
        assert row["outcome"] == "align_max_iterations" and row["retrieved"] == "x"
    else:  # the policy ran its --max-steps (the task itself is not done)
        assert row["outcome"] == "success" and record["replay_steps"] == steps
    if method == "vinn":
        assert all(s["demo"] == 0 for s in record["policy_steps"])  # the nearest frames' demo
    if method in ("bc", "bc-guapo"):  # make_test_models.py's Descend: v_z 0.01 m/s
        assert [s["twist"][2] for s in record["policy_steps"]] == pytest.approx([0.01] * steps)


def test_deploy_refusals_name_the_flag(artefacts, tmp_path, capsys):
    for flags, message in (
        (["--align-model", "align"], "--encoder-model: method 'rar' needs one"),
        (["--method", "bc"], "--policy-model: method 'bc' needs one"),
        (
            ["--align-model", "align", "--encoder-model", "encoder", "--policy-model", "policy_bc"],
            "--policy-model = ",
        ),
        (
            ["--method", "bc", "--policy-model", "policy_guapo"],
            "manifest.json: field 'policy.method': expected 'bc'",
        ),
        (
            ["--method", "bc-guapo", "--align-model", "align", "--encoder-model", "encoder"]
            + ["--policy-model", "policy_guapo"],
            "field 'goal_conditioned': true",
        ),
    ):
        rc, _, _ = deploy(artefacts, tmp_path, *flags)
        assert rc == 2
        assert message in capsys.readouterr().err, flags
