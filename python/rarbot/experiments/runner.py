"""One experiment end to end: build what its methods learn from (shared artefacts), run the
episodes not yet recorded, write results/<name>/{results.csv, figure.png, report.md}."""

from __future__ import annotations

import importlib
import json
import time
from pathlib import Path

from rarbot.experiments.artefacts import Artefacts
from rarbot.experiments.config import ExperimentConfig
from rarbot.experiments.engine import (
    EPISODES_FILE,
    Shard,
    pending,
    read_rows,
    row_key,
    run_shards,
    shards_of,
)

MODULES = {
    "general-objects": "rarbot.experiments.general_objects",
    "data-scaling": "rarbot.experiments.data_scaling",
    "replay-vs-policy": "rarbot.experiments.replay_vs_policy",
    "retrieval-backbones": "rarbot.experiments.retrieval_backbones",
}
STATE_FILE = "experiment.json"


def _results_hash(cfg: ExperimentConfig) -> str:
    """What the recorded episodes depend on (not how many workers ran them)."""
    d = cfg.to_dict()
    d.pop("workers")
    return ExperimentConfig.from_dict(d | {"workers": 1}).hash()


def selected(shards: list[Shard], only: list[str] | None) -> list[Shard]:
    """The shards of the variants labelled in `only` (all when None), in `only`'s order; an
    unknown label is refused naming the experiment's labels."""
    if not only:
        return shards
    labels = list(dict.fromkeys(s.variant.label for s in shards))
    unknown = [lab for lab in only if lab not in labels]
    if unknown:
        raise SystemExit(f"--only: unknown variant(s) {unknown}; this experiment has {labels}")
    return sorted(
        (s for s in shards if s.variant.label in only), key=lambda s: only.index(s.variant.label)
    )


def note_unfinished(report: Path, todo: list[Shard]) -> None:
    """Says in the report which variants still have episodes to run, so a partial table is
    never read as the whole experiment."""
    if not todo:
        return
    counts: dict[str, int] = {}
    for s in todo:
        counts[s.variant.label] = counts.get(s.variant.label, 0) + 1
    listed = ", ".join(f"{lab} ({n} object(s))" for lab, n in counts.items())
    with open(report, "a") as f:
        f.write(
            f"\n**Partial run.** Not yet recorded: {listed}. Rerun the same command to "
            f"complete it; the rows above stand.\n"
        )


def _check_resumable(out: Path, cfg: ExperimentConfig, force: bool) -> dict:
    state_path = out / STATE_FILE
    want = _results_hash(cfg)
    if state_path.exists() and not force:
        state = json.loads(state_path.read_text())
        if state.get("config_hash") != want:
            raise SystemExit(
                f"{state_path}: its episodes were run with config hash {state.get('config_hash')} "
                f"({state.get('config_source')}), this run's is {want} ({cfg.source}); "
                f"--force discards them, or choose another --out"
            )
        return state
    if force:
        (out / EPISODES_FILE).unlink(missing_ok=True)
    return {"config_hash": want, "config_source": cfg.source, "config": cfg.to_dict(), "runs": []}


def run_experiment(
    cfg: ExperimentConfig,
    out_root: Path,
    ray_address: str | None = None,
    force: bool = False,
    progress: bool = True,
    only: list[str] | None = None,
) -> dict[str, Path]:
    """`only`: the variant labels whose episodes this call runs (a long experiment spread over
    several sittings, the missing variants first); the report covers every recorded variant
    and names those not yet run."""
    out = Path(out_root) / cfg.name
    out.mkdir(parents=True, exist_ok=True)
    state = _check_resumable(out, cfg, force)
    (out / STATE_FILE).write_text(json.dumps(state, indent=1))
    module = importlib.import_module(MODULES[cfg.name])
    art = Artefacts(Path(out_root), force=force)
    t0 = time.monotonic()
    if cfg.name == "retrieval-backbones":
        if only:
            raise SystemExit("--only: retrieval-backbones has no episode variants to select")
        paths = module.run(cfg, art, out, force=force)
        ran = 0
    else:
        shards = shards_of(module.plan(cfg, art))
        t_prep = time.monotonic() - t0
        episodes = out / EPISODES_FILE
        todo = selected(shards, only)
        ran = run_shards(todo, episodes, cfg.workers, ray_address, progress=progress)
        keys = {s.key() for s in shards}
        rows = [r for r in read_rows(episodes) if row_key(r) in keys]
        paths = module.report(rows, cfg, out)
        note_unfinished(paths["report"], pending(shards, rows))
        state.setdefault("prepare_s", []).append(round(t_prep, 1))
    state["runs"].append(
        {
            "wall_s": round(time.monotonic() - t0, 1),
            "shards_run": ran,
            "engine": "ray" if ray_address is not None else f"local x{cfg.workers}",
            "finished": time.strftime("%Y-%m-%dT%H:%M:%S"),
        }
    )
    (out / STATE_FILE).write_text(json.dumps(state, indent=1))
    return paths
