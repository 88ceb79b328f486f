"""Table I of the paper: after the same alignment, replaying the demonstration against a
learnt closed-loop policy. Each task is trained and tested in isolation (its own memory of the
training object's demonstration(s) and autonomous observations, its own models) and tested on an
unseen object of the same class. Rows: alignment + replay of the task's demonstration, no
retrieval ("replay-oracle", the paper's "after manually selecting the task"), and BC-GUAPO with 1
and with 10 demonstrations."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from statistics import mean, pstdev

from rarbot.experiments import paper
from rarbot.experiments.artefacts import Artefacts
from rarbot.experiments.config import ExperimentConfig
from rarbot.experiments.engine import Variant
from rarbot.experiments.methods import method_variants
from rarbot.experiments.report import markdown_table, rates, write_csv

# The paper's tasks as catalog classes. The catalog's mug is a pour target, so "grasp mug" is
# its cup class (a mug-like handled cup, grasped); "pour" pours the held cup into its bowl.
TASK_CLASS = {
    "grasp_can": "can",
    "grasp_mug": "cup",
    "unscrew_bottle": "screwbottle",
    "pour": "bowl",
    "close_bottle": "bottle",
    "insert_bread": "toaster",
}


def task_objects(task: str, catalog_seed: int = 0) -> tuple[str, str]:
    """(the class's training object, its first unseen object of the same class)."""
    from rarbot.sim.catalog import catalog_objects

    cls = TASK_CLASS[task]
    objs = [o for o in catalog_objects(catalog_seed) if o.object_class == cls]
    train = [o.name for o in objs if o.split == "train"]
    intra = [o.name for o in objs if o.split == "intra"]
    if not train or not intra:
        raise ValueError(f"task {task!r}: class {cls!r} needs a training and an unseen object")
    return train[0], intra[0]


def plan(cfg: ExperimentConfig, art: Artefacts) -> list[Variant]:
    unknown = [t for t in cfg.tasks if t not in TASK_CLASS]
    if unknown or not cfg.tasks:
        raise ValueError(
            f"{cfg.source}: field 'tasks': expected some of {list(TASK_CLASS)}, got {cfg.tasks}"
        )
    out: list[Variant] = []
    every_task = [task_objects(t)[0] for t in cfg.tasks]
    for seed in cfg.seeds:
        for task in cfg.tasks:
            train, test = task_objects(task)
            memory = [train] if cfg.isolation else every_task
            for n in cfg.demos_per_object:
                methods = [m for m in cfg.methods if m == "bc-guapo" or n == 1]
                suffix = f"-{n}" if "bc-guapo" in methods else ""
                for v in method_variants(cfg, art, memory, [test], n, seed, methods, task=task):
                    label = f"bc-guapo{suffix}" if v.method == "bc-guapo" else v.label
                    out.append(replace(v, label=label))
    return out


def report(rows: list[dict], cfg: ExperimentConfig, out: Path) -> dict[str, Path]:
    per = rates(rows, ("label", "trained_task", "seed"))
    csv = write_csv(out / "results.csv", per)
    # the paper's row order: replay first, then BC-GUAPO by its number of demonstrations
    demos = {r["label"]: (r["method"] != "replay-oracle", r["demos"]) for r in rows}
    labels = sorted(demos, key=demos.get)
    tasks = [t for t in paper.TABLE_I_TASKS if any(r["trained_task"] == t for r in rows)]
    lines = []
    for lab in labels:
        # the task's rate, averaged over seeds; mean ± std over tasks as the paper's last column
        cells = []
        for t in tasks:
            rs = [e["rate"] for e in per if e["label"] == lab and e["trained_task"] == t]
            cells.append(mean(rs) if rs else None)
        done = [c for c in cells if c is not None]
        summary = f"{mean(done):.2f} ± {pstdev(done):.2f}" if done else "–"
        lines.append([lab, *("–" if c is None else f"{c:.2f}" for c in cells), summary])
        if lab in paper.TABLE_I:
            ref = dict(zip(paper.TABLE_I_TASKS, paper.TABLE_I[lab], strict=True))
            m, s = paper.TABLE_I_MEAN_STD[lab]
            lines.append([f"paper: {lab}", *(f"{ref[t]:.1f}" for t in tasks), f"{m:.2f} ± {s:.2f}"])
    table = markdown_table(["method / task", *tasks, "mean ± std over tasks"], lines)
    seeds_note = (
        f"Each cell is the mean over seeds {cfg.seeds}; "
        if len(cfg.seeds) > 1
        else f"Seed {cfg.seeds[0]}; "
    )
    scope = (
        "each task trained in isolation"
        if cfg.isolation
        else "one memory and its models over every task's training object"
    )
    objs = ", ".join(f"{t}: {task_objects(t)[0]} → {task_objects(t)[1]}" for t in tasks)
    md = out / "report.md"
    md.write_text(
        f"# replay-vs-policy (paper Table I)\n\n{len(rows)} episodes, {cfg.episodes} per task, "
        f"method and seed; {scope}; config `{cfg.source}`. {seeds_note}the ± is the standard deviation "
        f"over tasks, as in the paper. Trained on → tested on: {objs}.\n\n{table}\n\n"
        f"![replay vs policy](figure.png)\n"
    )
    return {"csv": csv, "report": md, "figure": plot(per, labels, tasks, out / "figure.png")}


def plot(per: list[dict], labels: list[str], tasks: list[str], path: Path) -> Path:
    """Bars: ours per task and method; markers: the paper's Table I values."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(2 + 1.3 * len(tasks), 3.2))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    width = 0.8 / max(1, len(labels))
    for i, lab in enumerate(labels):
        xs = [j + (i - (len(labels) - 1) / 2) * width for j in range(len(tasks))]
        ys = []
        for t in tasks:
            rs = [e["rate"] for e in per if e["label"] == lab and e["trained_task"] == t]
            ys.append(mean(rs) if rs else 0.0)
        c = colours[i % len(colours)]
        ax.bar(xs, ys, width, label=lab, color=c)
        if lab in paper.TABLE_I:
            ref = dict(zip(paper.TABLE_I_TASKS, paper.TABLE_I[lab], strict=True))
            ax.plot(xs, [ref[t] for t in tasks], "k_", markersize=14, markeredgewidth=2)
    ax.plot([], [], "k_", markersize=14, markeredgewidth=2, label="paper (real robot)")
    ax.set_xticks(range(len(tasks)))
    ax.set_xticklabels([t.replace("_", " ") for t in tasks], fontsize=8)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("success")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
