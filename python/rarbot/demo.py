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

from rarbot import constants as C
from rarbot.pipeline import run_stage

PAPER_SUCCESS = {"train": 0.80, "intra": 0.73, "inter": 0.67}
# The paper's protocol (Sec. IV-B): 10 episodes on each of 35 objects, the 10 training objects,
# 15 unseen objects of the training classes and 10 objects of novel classes. The catalog holds
# 25 intra-class objects; the protocol takes 15 of them, every class once before any twice.
PROTOCOL_INTRA = 15


@dataclass
class DemoConfig:
    out: Path
    quick: bool = False
    observations: int = 1000
    episodes: int = 10
    seed: int = 0
    align_config: str = "training/configs/align_demo.yaml"
    # Retrieval features: EfficientNet-Lite0 with ImageNet weights from a PyPI wheel, the one
    # pretrained encoder available offline (intra-class retrieval accuracy on simulator queries
    # 0.52 vs 0.27 for the buffer-trained contrastive encoder, see the README). With
    # "contrastive_rgbd" the demo trains that encoder on the buffer first (encoder_steps).
    encoder: str = "imagenet_effnet_lite0"
    encoder_steps: int = 400
    deploy_binary: Path = Path("build/cpp/cpp/apps/rarbot-deploy")
    # rarbot-deploy --refine: image registration after the network's stop (AlignConfig.refine)
    refine: bool = False
    # rarbot-deploy --[no-]follow-height: the object-height step after the stop
    # (AlignConfig.height; None: the runtime's default, on)
    follow_height: bool | None = None
    # rarbot-deploy --retrieval-state: retrieve among the demonstrations that started in the
    # robot's gripper state (None: the runtime's default, holding-width)
    retrieval_state: str | None = None
    force: bool = False
    workers: int = 2  # rarbot-deploy processes, one per core
    # None: every object of the split (collect) / of the protocol (deploy)
    train_objects: list[str] | None = None
    # "protocol" (the paper's 35 objects), "split:all|train|intra|inter" or comma-separated names
    test_objects: str = "protocol"
    # "kinematic": the simulator's fast collection with its scripted expert (rarbot collect
    # --out); "taught": as on a real arm, over gRPC: each training object's arm served by
    # `rarbot robot serve`, taught through teach mode by the scripted hand (rarbot teach) and
    # collected by real motion (rarbot collect --robot grpc://).
    memory_from: str = "kinematic"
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
        if getattr(args, "encoder", ""):
            cfg.encoder = args.encoder
        if getattr(args, "test_objects", ""):
            cfg.test_objects = args.test_objects
        if getattr(args, "refine", None) is not None:
            cfg.refine = args.refine
        if getattr(args, "follow_height", None) is not None:
            cfg.follow_height = args.follow_height
        if getattr(args, "memory_from", ""):
            cfg.memory_from = args.memory_from
        if getattr(args, "retrieval_state", None):
            cfg.retrieval_state = args.retrieval_state
        return cfg


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--out", default="out/demo", help="where buffers, models, records and pictures go"
    )
    parser.add_argument(
        "--quick", action="store_true", help="reduced set (~1 minute after the build)"
    )
    parser.add_argument(
        "--observations", type=int, default=0, help="autonomous observations per object"
    )
    parser.add_argument("--episodes", type=int, default=0, help="test episodes per object")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--force", action="store_true", help="redo stages whose outputs exist")
    parser.add_argument("--deploy-binary", default="", help="path to rarbot-deploy")
    parser.add_argument(
        "--test-objects",
        default="",
        help="deploy on: protocol (default; the paper's 35 objects), split:all (all 45), "
        "split:NAME, or comma-separated object names",
    )
    parser.add_argument(
        "--refine",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="deploy with registration refinement after the network's stop (default: "
        f"{'on' if DemoConfig.refine else 'off'})",
    )
    parser.add_argument(
        "--follow-height",
        action=argparse.BooleanOptionalAction,
        default=None,
        help=C.FOLLOW_HEIGHT_HELP,
    )
    parser.add_argument(
        "--retrieval-state", choices=C.RETRIEVAL_STATES, default=None, help=C.RETRIEVAL_STATE_HELP
    )
    parser.add_argument(
        "--memory-from",
        choices=("kinematic", "taught"),
        default="",
        help="build the memory by the simulator's kinematic collection (default) or as on a real "
        "arm over gRPC: teach mode + collection by real motion (rarbot teach / collect)",
    )
    parser.add_argument(
        "--encoder",
        default="",
        help="retrieval encoder (registry name; default imagenet_effnet_lite0; "
        "contrastive_rgbd is trained on the buffer first)",
    )


def _run(stage: str, argv: list[str], done_marker: Path, cfg: DemoConfig, ok_codes=(0,)) -> None:
    if run_stage("demo", stage, argv, done_marker, force=cfg.force, ok_codes=ok_codes):
        cfg.stages_done.append(stage)


def run_demo(cfg: DemoConfig) -> dict:
    py = [sys.executable, "-m", "rarbot.cli"]
    out = cfg.out
    out.mkdir(parents=True, exist_ok=True)
    buffer = out / "buffer"
    models = out / "models"
    align_dir = models / "align"
    enc_dir = models / f"enc_{cfg.encoder}"  # as `rarbot export-encoder` names it
    t_start = time.monotonic()

    objects = ["--objects", *cfg.train_objects] if cfg.train_objects else ["--split", "train"]
    if cfg.memory_from == "taught":
        _collect_taught(cfg, py, buffer)
    else:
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
    _encoder_stages(cfg, py, buffer, enc_dir, out / f".features-{cfg.encoder}")

    results = out / "results.json"
    if not cfg.deploy_binary.exists():
        raise SystemExit(f"[demo] {cfg.deploy_binary} not found: run `make build` first")
    if results.exists() and not cfg.force:
        print(f"[demo] deploy: already done ({results}); --force redoes it", flush=True)
    else:
        deploy_in_parallel(cfg, buffer, align_dir, enc_dir, results)
    summary = json.loads(results.read_text())
    print_summary(summary, out, time.monotonic() - t_start)
    return summary


def _collect_taught(cfg: DemoConfig, py: list[str], buffer: Path) -> None:
    """The memory as a user with a real arm builds it, through the gRPC bridge only: per
    training object the simulated arm is served in a child process (`rarbot robot serve`),
    taught by the simulator's scripted hand through teach mode (`rarbot teach --hand
    scripted`), put back at the taught placement (SimControl.Reset) and collects its
    observations by real motion (`rarbot collect --robot grpc://`)."""
    import grpc

    from rarbot.robots.child import served_in_child
    from rarbot.robots.proto import robot_pb2 as pb
    from rarbot.robots.proto import robot_pb2_grpc as pb_grpc
    from rarbot.sim.catalog import catalog_objects

    specs = {o.name: o for o in catalog_objects(0)}
    names = cfg.train_objects or [o.name for o in catalog_objects(0, "train")]
    done_dir = cfg.out / ".taught"
    done_dir.mkdir(parents=True, exist_ok=True)
    for name in names:
        marker = done_dir / f"{name}.done"
        if marker.exists() and not cfg.force:
            print(f"[demo] teach + collect {name}: already done ({marker})", flush=True)
            continue
        spec = specs[name]
        serve = ["--driver", "sim", "--object", name, "--seed", str(cfg.seed)]
        with served_in_child(*serve) as address:
            url = f"grpc://{address}"
            teach = ["teach", "--robot", url, "--memory", str(buffer), "--name", name]
            teach += ["--task", spec.task, "--class", spec.object_class, "--split", spec.split]
            teach += ["--symmetry", str(spec.rotational_symmetry), "--hand", "scripted"]
            teach += ["--replace"]
            _run(f"teach {name}", py + teach, marker, cfg)
            pb_grpc.SimControlStub(grpc.insecure_channel(address)).Reset(
                pb.ResetRequest(seed=cfg.seed), timeout=60
            )
            collect = ["collect", "--robot", url, "--memory", str(buffer), "--demo", name]
            collect += ["--observations", str(cfg.observations), "--seed", str(cfg.seed)]
            collect += ["--check-every", "250", "--resume"]
            _run(f"collect {name}", py + collect, marker, cfg)
        marker.touch()


def _encoder_stages(cfg: DemoConfig, py: list[str], buffer: Path, enc_dir: Path, done: Path):
    """Exports (or, for the buffer-trained contrastive encoder, trains) the retrieval encoder
    into enc_dir (TorchScript + manifest for the C++ runtime), then stores its features for
    every buffer observation: the runtime's index."""
    weights: list[str] = []
    if cfg.encoder == "contrastive_rgbd":
        # Trained self-supervised on the buffer's own observations (no download needed).
        train = ["train-encoder", "--buffer", str(buffer), "--out", str(enc_dir)]
        train += ["--steps", str(cfg.encoder_steps)]
        _run("train-encoder", py + train, enc_dir / "manifest.json", cfg)
        weights = ["--weights", str(enc_dir / "encoder.pt")]
    else:
        export = ["export-encoder", "--encoder", cfg.encoder, "--out", str(enc_dir)]
        _run("export-encoder", py + export, enc_dir / "manifest.json", cfg)
    # The method retrieves over the observations only; the demonstration frames' features are
    # the baselines' (docs/baselines.md) and would add minutes here.
    extract = ["extract-features", "--buffer", str(buffer), "--encoder", cfg.encoder, *weights]
    extract += ["--no-frames"]
    _run("extract-features", py + extract, done, cfg)
    done.touch()


def _protocol_objects(cfg: DemoConfig) -> list[str]:
    """--test-objects as object names: 'protocol', 'split:NAME' or comma-separated names (one
    resolver with `rarbot experiment`'s, rarbot.experiments.methods.resolve_objects)."""
    from rarbot.experiments.methods import resolve_objects

    spec = cfg.test_objects
    if spec == "protocol" or spec.startswith("split:"):
        return resolve_objects(spec)
    return resolve_objects(spec.split(","))


def paper_protocol(objects: list) -> list[str]:
    """Training and inter-class objects, and PROTOCOL_INTRA intra-class objects taken round-robin
    over their classes (catalog order within a class)."""
    by_class: dict[str, list[str]] = {}
    for o in objects:
        if o.split == "intra":
            by_class.setdefault(o.object_class, []).append(o.name)
    intra: list[str] = []
    for rank in range(max((len(v) for v in by_class.values()), default=0)):
        for names in by_class.values():
            if rank < len(names) and len(intra) < PROTOCOL_INTRA:
                intra.append(names[rank])
    chosen = set(intra)
    return [o.name for o in objects if o.split != "intra" or o.name in chosen]


def deploy_in_parallel(
    cfg: DemoConfig, buffer: Path, align_dir: Path, enc_dir: Path, results: Path
) -> None:
    """Runs rarbot-deploy as one process per core (LibTorch and MuJoCo on one thread each) over
    interleaved shares of the objects, then merges their results into `results`."""
    objects = _protocol_objects(cfg)
    workers = max(1, min(cfg.workers, len(objects)))
    procs, parts = [], []
    t0 = time.monotonic()
    for k in range(workers):
        share = objects[k::workers]
        part = results.with_name(f"results.part{k}.json")
        argv = [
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
            ",".join(share),
            "--episodes",
            str(cfg.episodes),
            "--seed",
            str(cfg.seed + 1000),
            "--threads",
            "1",
            "--out",
            str(part),
            "--records",
            str(results.with_name(f"episodes.part{k}.jsonl")),
            *(["--refine"] if cfg.refine else []),
            *_follow_height_flag(cfg.follow_height),
            *(["--retrieval-state", cfg.retrieval_state] if cfg.retrieval_state else []),
        ]
        print(f"\n[demo] deploy worker {k}: {shlex.join(argv)}", flush=True)
        procs.append(subprocess.Popen(argv))
        parts.append(part)
    codes = [p.wait() for p in procs]
    if any(codes):
        raise SystemExit(
            f"[demo] deploy failed (exit codes {codes}); rerun the commands above to see why"
        )
    merged = merge_results([json.loads(p.read_text()) for p in parts])
    results.write_text(json.dumps(merged, indent=1))
    with open(results.with_name("episodes.jsonl"), "w") as out:
        for k in range(workers):
            out.write(results.with_name(f"episodes.part{k}.jsonl").read_text())
    print(
        f"[demo] deploy: {len(merged['episodes'])} episodes on {workers} workers in "
        f"{time.monotonic() - t0:.0f} s",
        flush=True,
    )
    cfg.stages_done.append("deploy")


def _follow_height_flag(value: bool | None) -> list[str]:
    """rarbot-deploy's flag for DemoConfig.follow_height (None: the runtime's default)."""
    if value is None:
        return []
    return ["--follow-height" if value else "--no-follow-height"]


def merge_results(parts: list[dict]) -> dict:
    """One results document from several rarbot-deploy runs over disjoint objects."""
    episodes = [e for p in parts for e in p["episodes"]]
    by_split: dict[str, dict] = {}
    outcomes: dict[str, int] = {}
    for e in episodes:
        s = by_split.setdefault(e["split"], {"episodes": 0, "success": 0})
        s["episodes"] += 1
        s["success"] += int(bool(e["success"]))
        outcomes[e["outcome"]] = outcomes.get(e["outcome"], 0) + 1
    for s in by_split.values():
        s["rate"] = s["success"] / s["episodes"]
    merged = {k: v for k, v in parts[0].items() if k not in ("episodes", "summary")}
    merged["episodes"] = episodes
    merged["summary"] = {"by_split": by_split, "outcomes": outcomes}
    return merged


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
    print(f"  runtime outcomes (alignment + replay, before the task check): {outcomes}")
    print(f"[demo] finished in {seconds / 60:.1f} min")
    print(f"[demo] pictures: {chart}, {out / 'models' / 'align' / 'learning_curve.png'}")
    print(
        f"[demo] records: {out / 'episodes.jsonl'}, {out / 'results.json'}, "
        + ", ".join(str(p) for p in tables.values())
    )


def main(args: argparse.Namespace) -> int:
    run_demo(DemoConfig.from_args(args))
    return 0
