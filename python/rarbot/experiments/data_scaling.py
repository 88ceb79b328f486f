"""Fig. 4 of the paper: every method with 1 and with 10 demonstrations per training object,
success averaged over all test objects (training, intra- and inter-class)."""

from __future__ import annotations

from pathlib import Path

from rarbot.experiments import paper
from rarbot.experiments.artefacts import Artefacts
from rarbot.experiments.config import ExperimentConfig
from rarbot.experiments.engine import Variant
from rarbot.experiments.methods import method_variants, resolve_objects
from rarbot.experiments.report import markdown_table, rates, write_csv


def plan(cfg: ExperimentConfig, art: Artefacts) -> list[Variant]:
    train, test = resolve_objects(cfg.train_objects), resolve_objects(cfg.test_objects)
    return [
        v
        for s in cfg.seeds
        for n in cfg.demos_per_object
        for v in method_variants(cfg, art, train, test, n, s)
    ]


def report(rows: list[dict], cfg: ExperimentConfig, out: Path) -> dict[str, Path]:
    labels = list(dict.fromkeys(r["label"] for r in rows))
    demos = sorted({r["demos"] for r in rows})
    overall = rates(rows, ("label", "demos"))
    by_split = rates(rows, ("label", "demos", "split"))
    # one file: the figure's all-object rates (split "all"), then per split
    csv = write_csv(out / "results.csv", [{**e, "split": "all"} for e in overall] + by_split)
    cell = {(e["label"], e["demos"]): e for e in overall}

    def fmt(lab: str, n: int) -> str:
        e = cell.get((lab, n))
        return "–" if e is None else f"{e['rate']:.2f} [{e['ci_low']:.2f}, {e['ci_high']:.2f}]"

    table = markdown_table(
        ["method", *(f"{n} demo(s) per object" for n in demos)],
        [[lab, *(fmt(lab, n) for n in demos)] for lab in labels],
    )
    md = out / "report.md"
    md.write_text(
        f"# data-scaling (paper Fig. 4)\n\n{len(rows)} episodes; {cfg.episodes} per object, "
        f"method and data size; seeds {cfg.seeds}; config `{cfg.source}`.\n\n"
        f"Success over all test objects [Wilson 95% interval]:\n\n{table}\n\n"
        f"The paper's Fig. 4 is a plot without printed values. Its finding: "
        f"{paper.FIG4_FINDING}\n\n![data scaling](figure.png)\n"
    )
    return {"csv": csv, "report": md, "figure": plot(overall, labels, demos, out / "figure.png")}


def plot(overall: list[dict], labels: list[str], demos: list[int], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(1.6 + 1.4 * len(labels), 3.2))
    width = 0.8 / max(1, len(demos))
    for i, n in enumerate(demos):
        rate = {e["label"]: e for e in overall if e["demos"] == n}
        xs = [j + (i - (len(demos) - 1) / 2) * width for j in range(len(labels))]
        ys = [rate[lab]["rate"] if lab in rate else 0.0 for lab in labels]
        err = [
            [
                y - rate[lab]["ci_low"] if lab in rate else 0
                for lab, y in zip(labels, ys, strict=True)
            ],
            [
                rate[lab]["ci_high"] - y if lab in rate else 0
                for lab, y in zip(labels, ys, strict=True)
            ],
        ]
        ax.bar(xs, ys, width, yerr=err, capsize=3, label=f"{n} demo(s) / object")
    ax.set_xticks(range(len(labels)))
    ax.set_xticklabels(labels)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("success (all test objects)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
