"""Reproduce an experiment of the paper in simulation, beside the paper's numbers.

    rarbot experiment general-objects      Fig. 6: every method, 1 demonstration per object
    rarbot experiment data-scaling         Fig. 4: every method with 1 and 10 demonstrations
    rarbot experiment replay-vs-policy     Table I: replay vs BC-GUAPO-1 / -10 after alignment
    rarbot experiment retrieval-backbones  Fig. 5: retrieval accuracy of the encoders

Writes OUT/<name>/{results.csv, figure.png, report.md, episodes.jsonl}. Resumable: a rerun
skips the stages and episodes already done (the memories and models are shared between
experiments under OUT/.artefacts). --quick is a first look in minutes; --ray runs the episodes
on Ray (a local one, or a cluster's address)."""

from __future__ import annotations

import argparse
from pathlib import Path

from rarbot.eval.parallel import add_ray_argument
from rarbot.experiments.config import EXPERIMENTS, ExperimentConfig, config_path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", choices=EXPERIMENTS)
    parser.add_argument(
        "--config", type=Path, default=None, help="default training/configs/experiments/NAME.yaml"
    )
    parser.add_argument("--quick", action="store_true", help="the config's quick: overrides")
    parser.add_argument("--out", type=Path, default=Path("results"))
    parser.add_argument("--workers", type=int, default=0, help="episode workers (default: config)")
    add_ray_argument(parser, "--out and the repository")
    parser.add_argument("--force", action="store_true", help="redo every stage and episode")
    parser.add_argument(
        "--only",
        action="append",
        metavar="LABEL",
        help="run only this variant's episodes (repeatable, e.g. 'vinn (k=5)'); the report "
        "covers every variant recorded and names those not yet run",
    )


def main(args: argparse.Namespace) -> int:
    from rarbot.experiments.runner import run_experiment

    cfg = ExperimentConfig.load(args.config or config_path(args.name), quick=args.quick)
    if cfg.name != args.name:
        raise SystemExit(f"{cfg.source}: field 'name': expected {args.name!r}, got {cfg.name!r}")
    if args.workers:
        cfg.workers = args.workers
    paths = run_experiment(cfg, args.out, ray_address=args.ray, force=args.force, only=args.only)
    print((paths["report"]).read_text())
    print("wrote " + ", ".join(str(p) for p in paths.values()))
    return 0
