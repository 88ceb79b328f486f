"""Fig. 5 of the paper: how often each retrieval encoder, given an observation of an unseen
object of a training class, retrieves an observation of that class from the training memory.
Queries are the autonomous observations of the unseen objects, collected with the current
sampler (as the method's live observations are); the evaluator is `rarbot eval-retrieval`'s."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

from rarbot.experiments import paper
from rarbot.experiments.artefacts import Artefacts, MemorySpec
from rarbot.experiments.config import ExperimentConfig
from rarbot.experiments.methods import resolve_objects
from rarbot.experiments.report import markdown_table

QUERY_SEED = 7  # query placements apart from the memory's (docs/retrieval.md's queries)


def run(cfg: ExperimentConfig, art: Artefacts, out: Path, force: bool = False) -> dict[str, Path]:
    from rarbot.buffer import MemoryBuffer
    from rarbot.retrieval.evaluate import run_evaluation

    if not cfg.encoders:
        raise ValueError(f"{cfg.source}: field 'encoders': expected a non-empty list")
    seed = cfg.seeds[0]
    train = resolve_objects(cfg.train_objects)
    queries = resolve_objects(cfg.test_objects)
    memory = art.memory(MemorySpec(tuple(train), 1, cfg.observations, seed))
    qspec = MemorySpec(tuple(queries), 1, cfg.query_observations, QUERY_SEED + seed)
    query_buffer = art.memory(qspec)
    evaluated = out / "eval"
    if force or not (evaluated / "retrieval_accuracy.csv").exists():
        run_evaluation(
            MemoryBuffer.open(memory), MemoryBuffer.open(query_buffer), cfg.encoders, evaluated
        )
    with open(evaluated / "retrieval_accuracy.csv") as f:
        accs = list(csv.DictReader(f))
    shutil.copyfile(evaluated / "retrieval_accuracy.csv", out / "results.csv")
    shutil.copyfile(evaluated / "retrieval_accuracy.png", out / "figure.png")
    lines = [
        [
            a["encoder"],
            a["weights"],
            a["split"],
            f"same {a['criterion']}",
            f"{float(a['accuracy']):.3f} [{float(a['ci_low']):.3f}, {float(a['ci_high']):.3f}]",
            a["n"],
        ]
        for a in accs
    ]
    table = markdown_table(["encoder", "weights", "queries", "hit", "accuracy [95%]", "n"], lines)
    md = out / "report.md"
    md.write_text(
        f"# retrieval-backbones (paper Fig. 5)\n\nMemory: {len(train)} training objects x "
        f"{cfg.observations} observations; queries: {len(queries)} unseen objects x "
        f"{cfg.query_observations} observations (seed {QUERY_SEED + seed}); config "
        f"`{cfg.source}`. Encoders whose official weights are not on disk run with random "
        f"weights (`weights` column): `rarbot weights fetch NAME` on a connected machine, then "
        f"rerun with `--force`.\n\n{table}\n\nThe paper's Fig. 5 is a plot without printed "
        f"values. Its finding: {paper.FIG5_FINDING}\n\n![retrieval accuracy](figure.png)\n"
        f"![query -> retrieved](eval/retrieval_gallery.png)\n"
    )
    return {"csv": out / "results.csv", "report": md, "figure": out / "figure.png"}
