"""``rarbot demo``: the main job, end to end, in simulation.

collect (Algorithm 1) -> train the alignment network -> train/extract retrieval features ->
export TorchScript -> run the C++ runtime (Algorithm 2: retrieve, align, replay) on the test
protocol -> print success by split beside the paper's figures.

Every stage is a separate ``rarbot`` verb; this module only sequences them, so each stage can be
rerun alone (the commands are printed). Stages whose outputs exist are skipped (--force redoes).
"""

from __future__ import annotations

import argparse
import json
import shlex
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

PAPER_SUCCESS = {"train": 0.80, "intra": 0.73, "inter": 0.67}


@dataclass
class DemoConfig:
    out: Path
    quick: bool = False
    observations: int = 1000
    episodes: int = 10
    seed: int = 0
    align_config: str = "training/configs/align_demo.yaml"
    encoder: str = "contrastive_rgbd"
    encoder_steps: int = 400
    deploy_binary: Path = Path("build/cpp/cpp/apps/rarbot-deploy")
    force: bool = False
    # None: every object of the split (collect) / of the protocol (deploy)
    train_objects: list[str] | None = None
    test_objects: str = "split:all"
    stages_done: list[str] = field(default_factory=list)

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> DemoConfig:
        cfg = cls(out=Path(args.out), quick=args.quick, seed=args.seed, force=args.force)
        if args.quick:
            cfg.observations = 300
            cfg.episodes = 2
            cfg.encoder_steps = 100
            cfg.align_config = "training/configs/align_demo_quick.yaml"
            # three grasp objects and one unseen object of each of their classes
            cfg.train_objects = ["can_train_0", "box_train_0", "cup_train_0"]
            cfg.test_objects = (
                "can_train_0,box_train_0,cup_train_0,can_intra_0,box_intra_0,cup_intra_0"
            )
        if args.observations:
            cfg.observations = args.observations
        if args.episodes:
            cfg.episodes = args.episodes
        if args.deploy_binary:
            cfg.deploy_binary = Path(args.deploy_binary)
        return cfg


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--out", default="out/demo", help="where buffers, models, records and pictures go"
    )
    parser.add_argument("--quick", action="store_true", help="reduced set (~5 minutes)")
    parser.add_argument(
        "--observations", type=int, default=0, help="autonomous observations per object"
    )
    parser.add_argument("--episodes", type=int, default=0, help="test episodes per object")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--force", action="store_true", help="redo stages whose outputs exist")
    parser.add_argument("--deploy-binary", default="", help="path to rarbot-deploy")


def _run(stage: str, argv: list[str], done_marker: Path, cfg: DemoConfig, ok_codes=(0,)) -> None:
    if done_marker.exists() and not cfg.force:
        print(f"[demo] {stage}: already done ({done_marker}); --force redoes it", flush=True)
        return
    print(f"\n[demo] {stage}: {shlex.join(argv)}", flush=True)
    t0 = time.monotonic()
    rc = subprocess.run(argv).returncode
    if rc not in ok_codes:
        raise SystemExit(f"[demo] {stage} failed (exit {rc}); rerun the command above to see why")
    print(f"[demo] {stage}: done in {time.monotonic() - t0:.0f} s", flush=True)
    cfg.stages_done.append(stage)


def run_demo(cfg: DemoConfig) -> dict:
    py = [sys.executable, "-m", "rarbot.cli"]
    out = cfg.out
    out.mkdir(parents=True, exist_ok=True)
    buffer = out / "buffer"
    models = out / "models"
    align_dir = models / "align"
    enc_dir = models / "encoder"
    t_start = time.monotonic()

    objects = ["--objects", *cfg.train_objects] if cfg.train_objects else ["--split", "train"]
    _run(
        "collect",
        py
        + [
            "collect",
            *objects,
            "--out",
            str(buffer),
            "--observations",
            str(cfg.observations),
            "--seed",
            str(cfg.seed),
        ],
        buffer / "manifest.json",
        cfg,
    )
    _run(
        "train-align",
        py
        + [
            "train-align",
            "--buffer",
            str(buffer),
            "--config",
            cfg.align_config,
            "--out",
            str(align_dir),
        ],
        align_dir / "manifest.json",
        cfg,
    )
    # Retrieval features that are meaningful offline: the contrastive RGB-D encoder trained
    # self-supervised on the buffer's own observations (no downloadable weights needed).
    _run(
        "train-encoder",
        py
        + [
            "train-encoder",
            "--buffer",
            str(buffer),
            "--out",
            str(enc_dir),
            "--steps",
            str(cfg.encoder_steps),
        ],
        enc_dir / "manifest.json",
        cfg,
    )
    _run(
        "extract-features",
        py
        + [
            "extract-features",
            "--buffer",
            str(buffer),
            "--encoder",
            cfg.encoder,
            "--weights",
            str(enc_dir / "encoder.pt"),
        ],
        out / ".features-done",
        cfg,
    )
    (out / ".features-done").touch()

    results = out / "results.json"
    if not cfg.deploy_binary.exists():
        raise SystemExit(f"[demo] {cfg.deploy_binary} not found: run `make build` first")
    _run(
        "deploy",
        [
            str(cfg.deploy_binary),
            "--buffer",
            str(buffer),
            "--align-model",
            str(align_dir),
            "--encoder-model",
            str(enc_dir),
            "--robot",
            "sim",
            "--objects",
            cfg.test_objects,
            "--episodes",
            str(cfg.episodes),
            "--seed",
            str(cfg.seed + 1000),
            "--out",
            str(results),
            "--records",
            str(out / "episodes.jsonl"),
        ],
        results if not cfg.force else out / ".never",
        cfg,
    )
    summary = json.loads(results.read_text())
    print_summary(summary, out, time.monotonic() - t_start)
    return summary


def print_summary(results: dict, out: Path, seconds: float) -> None:
    """Success by split beside the paper's, plus the tables and the Fig. 6-style bar chart."""
    from rarbot.eval.report import plot_success, write_tables

    rows = results["episodes"]
    by_split = results["summary"]["by_split"]
    tables = write_tables(rows, out)
    chart = plot_success(rows, out / "success_per_object.png")
    print("\n[demo] success rate by split (rarbot in simulation vs the paper's real-robot figures)")
    print(f"  {'split':<8} {'episodes':>8} {'rarbot':>8} {'paper':>8}")
    for split in ("train", "intra", "inter"):
        if split in by_split:
            s = by_split[split]
            print(f"  {split:<8} {s['episodes']:>8} {s['rate']:>8.2f} {PAPER_SUCCESS[split]:>8.2f}")
    outcomes = ", ".join(f"{k}={v}" for k, v in sorted(results["summary"]["outcomes"].items()))
    print(f"  outcomes: {outcomes}")
    print(f"[demo] finished in {seconds / 60:.1f} min")
    print(f"[demo] pictures: {chart}, {out / 'models' / 'align' / 'learning_curve.png'}")
    print(
        f"[demo] records: {out / 'episodes.jsonl'}, {out / 'results.json'}, "
        + ", ".join(str(p) for p in tables.values())
    )


def main(args: argparse.Namespace) -> int:
    run_demo(DemoConfig.from_args(args))
    return 0
