"""Fig. 6 of the paper: every method with one demonstration per training object, N episodes on
each test object (the paper's 35 by default); success per object and per split."""

from __future__ import annotations

from pathlib import Path

from rarbot.experiments import paper
from rarbot.experiments.artefacts import Artefacts
from rarbot.experiments.config import ExperimentConfig
from rarbot.experiments.engine import Variant
from rarbot.experiments.methods import method_variants, resolve_objects
from rarbot.experiments.report import markdown_table, rates, write_csv

SPLITS = ("train", "intra", "inter")
SPLIT_TITLES = {"train": "training objects", "intra": "unseen, same class", "inter": "unseen class"}


def plan(cfg: ExperimentConfig, art: Artefacts) -> list[Variant]:
    train, test = resolve_objects(cfg.train_objects), resolve_objects(cfg.test_objects)
    demos = cfg.demos_per_object[0]
    return [v for s in cfg.seeds for v in method_variants(cfg, art, train, test, demos, s)]


def report(rows: list[dict], cfg: ExperimentConfig, out: Path) -> dict[str, Path]:
    labels = list(dict.fromkeys(r["label"] for r in rows))
    per_object = rates(rows, ("label", "split", "object"))
    per_split = rates(rows, ("label", "split"))
    overall = {e["label"]: e for e in rates(rows, ("label",))}
    csv = write_csv(out / "results.csv", per_object)
    cell = {(e["label"], e["split"]): e for e in per_split}

    def fmt(label: str, split: str) -> str:
        e = cell.get((label, split))
        return "–" if e is None else f"{e['rate']:.2f} [{e['ci_low']:.2f}, {e['ci_high']:.2f}]"

    lines = [[lab, *(fmt(lab, s) for s in SPLITS), f"{overall[lab]['rate']:.2f}"] for lab in labels]
    lines.append(
        ["paper: rar (real robot)", *(f"{paper.RAR_BY_SPLIT[s]:.2f}" for s in SPLITS), "–"]
    )
    table = markdown_table(["method", *(SPLIT_TITLES[s] for s in SPLITS), "all"], lines)
    md = out / "report.md"
    md.write_text(
        f"# general-objects (paper Fig. 6)\n\n"
        f"{len(rows)} episodes; {cfg.episodes} per object and method; "
        f"{cfg.demos_per_object[0]} demonstration(s) per training object; seeds {cfg.seeds}; "
        f"config `{cfg.source}`.\n\nSuccess rate [Wilson 95% interval]:\n\n{table}\n\n"
        f"The paper prints the method's split means only; its baselines' bars are a plot. "
        f"Its finding: {paper.FIG6_FINDING}\n\n![success per object](figure.png)\n"
    )
    png = plot(per_object, per_split, labels, out / "figure.png")
    return {"csv": csv, "report": md, "figure": png}


def plot(per_object: list[dict], per_split: list[dict], labels: list[str], path: Path) -> Path:
    """The paper's layout: one bar chart per split, objects along x, a bar per method, each
    method's split mean as a dashed line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    splits = [s for s in SPLITS if any(e["split"] == s for e in per_object)]
    fig, axes = plt.subplots(len(splits), 1, figsize=(12, 2.8 * len(splits)), squeeze=False)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    width = 0.8 / max(1, len(labels))
    for ax, split in zip(axes[:, 0], splits, strict=True):
        objects = list(dict.fromkeys(e["object"] for e in per_object if e["split"] == split))
        for i, lab in enumerate(labels):
            rate = {e["object"]: e["rate"] for e in per_object if e["label"] == lab}
            xs = [j + (i - (len(labels) - 1) / 2) * width for j in range(len(objects))]
            colour = colours[i % len(colours)]
            ax.bar(xs, [rate.get(o, 0.0) for o in objects], width, label=lab, color=colour)
            mean = [e["rate"] for e in per_split if e["label"] == lab and e["split"] == split]
            if mean:
                ax.axhline(mean[0], color=colour, linestyle="--", linewidth=1)
        ax.set_xticks(range(len(objects)))
        ax.set_xticklabels(objects, rotation=45, ha="right", fontsize=7)
        ax.set_ylim(0, 1.05)
        ax.set_ylabel("success")
        ax.set_title(SPLIT_TITLES[split], fontsize=10)
    axes[0, 0].legend(ncol=len(labels), fontsize=8, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
