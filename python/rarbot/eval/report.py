"""Result tables (CSV, markdown) and the per-object success bar chart (paper Fig. 6)."""

from __future__ import annotations

import csv
from collections import defaultdict
from pathlib import Path

from rarbot import constants as C


def per_object(rows: list[dict]) -> list[dict]:
    """Success rate per object, ordered train, intra, inter, then by name."""
    acc: dict[str, dict] = {}
    for r in rows:
        a = acc.setdefault(
            r["object"],
            {
                "object": r["object"],
                "split": r["split"],
                "task": r["task"],
                "episodes": 0,
                "successes": 0,
            },
        )
        a["episodes"] += 1
        a["successes"] += int(bool(r["success"]))
    order = {s: i for i, s in enumerate(C.SPLITS)}
    out = sorted(acc.values(), key=lambda a: (order.get(a["split"], 99), a["object"]))
    for a in out:
        a["success_rate"] = a["successes"] / a["episodes"]
    return out


def per_group(rows: list[dict], key: str) -> dict[str, float]:
    """Mean over objects of the per-object success rate, grouped by `key` (split or task)."""
    groups: dict[str, list[float]] = defaultdict(list)
    for a in per_object(rows):
        groups[a[key]].append(a["success_rate"])
    return {g: sum(v) / len(v) for g, v in groups.items()}


def write_tables(rows: list[dict], out_dir: Path) -> dict[str, Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {
        "episodes_csv": out_dir / "episodes.csv",
        "objects_csv": out_dir / "objects.csv",
        "markdown": out_dir / "results.md",
    }
    if rows:
        with open(paths["episodes_csv"], "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    objs = per_object(rows)
    with open(paths["objects_csv"], "w", newline="") as f:
        w = csv.DictWriter(
            f, fieldnames=["object", "split", "task", "episodes", "successes", "success_rate"]
        )
        w.writeheader()
        w.writerows(objs)
    lines = ["| split | mean success |", "| --- | --- |"]
    for split, mean in per_group(rows, "split").items():
        lines.append(f"| {C.SPLIT_LABELS.get(split, split)} | {100 * mean:.1f}% |")
    lines += ["", "| task | mean success |", "| --- | --- |"]
    for task, mean in sorted(per_group(rows, "task").items()):
        lines.append(f"| {task} | {100 * mean:.1f}% |")
    lines += [
        "",
        "| object | split | task | episodes | success |",
        "| --- | --- | --- | --- | --- |",
    ]
    for a in objs:
        lines.append(
            f"| {a['object']} | {a['split']} | {a['task']} | {a['episodes']} | {100 * a['success_rate']:.0f}% |"
        )
    paths["markdown"].write_text("\n".join(lines) + "\n")
    return paths


def plot_success(rows: list[dict], path: Path, title: str = "RAR success per object") -> Path:
    """Bars per object grouped train / intra-class / inter-class, each group's mean dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    objs = per_object(rows)
    colours = {"train": "#4C72B0", "intra": "#55A868", "inter": "#C44E52"}
    fig, ax = plt.subplots(figsize=(max(6.0, 0.28 * len(objs) + 2), 3.6))
    x = 0.0
    ticks, labels = [], []
    for split in C.SPLITS:
        group = [a for a in objs if a["split"] == split]
        if not group:
            continue
        xs = [x + i for i in range(len(group))]
        ax.bar(
            xs,
            [100 * a["success_rate"] for a in group],
            color=colours[split],
            width=0.8,
            label=C.SPLIT_LABELS[split],
        )
        mean = 100 * sum(a["success_rate"] for a in group) / len(group)
        ax.hlines(
            mean,
            xs[0] - 0.4,
            xs[-1] + 0.4,
            colors=colours[split],
            linestyles="dashed",
            linewidth=1.5,
        )
        ticks += xs
        labels += [a["object"] for a in group]
        x = xs[-1] + 2.0
    ax.set_xticks(ticks, labels, rotation=90, fontsize=7)
    ax.set_ylabel("success rate (%)")
    ax.set_ylim(0, 105)
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
