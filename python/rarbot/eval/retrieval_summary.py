"""What retrieval picked, per split: how often the retrieved demonstration is of the episode's
task and of its object's class, beside success (the columns of docs/results.md).

    python -m rarbot.eval.retrieval_summary --records out/demo/episodes.jsonl \
        --buffer out/demo/buffer

A wrong task cannot succeed by replay: a grasp replayed while holding a cup pours nothing. The
table says how many failures retrieval explains before alignment is looked at.

    python -m rarbot.eval.retrieval_summary --records R --buffer B --by-height [--task grasp]

splits the unseen objects' right-task episodes by how far the object's own bottleneck height
(the catalog's) is from the retrieved demonstration object's: the aligner stops at the
retrieved view's height and the replay descends by the demonstration's own distance.

    python -m rarbot.eval.retrieval_summary --records R --buffer B --causes

counts each split's failures by cause, in the order they happen: another task's demonstration
retrieved; the right task, alignment did not converge; converged, the replay failed (the
by-cause tables of docs/alignment.md and docs/results.md)."""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

from rarbot import constants as C


def demo_labels(buffer_dir: str | Path) -> dict[str, dict]:
    """{demo name: {task, object_class, object_id}} from the buffer's manifest."""
    path = Path(buffer_dir) / "manifest.json"
    try:
        manifest = json.loads(path.read_text())
        return {
            d["name"]: {k: d[k] for k in ("task", "object_class", "object_id")}
            for d in manifest["demos"]
        }
    except (OSError, json.JSONDecodeError, KeyError, TypeError) as exc:
        raise ValueError(f"{path}: expected a rarbot buffer manifest with demos[]: {exc}") from exc


def catalog_classes(catalog_seed: int = 0) -> dict[str, str]:
    """{object name: class} of the procedural catalog the episodes ran on."""
    from rarbot.sim.catalog import catalog_objects

    return {o.name: o.object_class for o in catalog_objects(catalog_seed)}


def by_split(acc: dict[str, dict]) -> list[dict]:
    """{split: counts} as rows {split, **counts} in C.SPLITS order, unknown splits last."""
    order = {s: i for i, s in enumerate(C.SPLITS)}
    return [
        {"split": split, **a}
        for split, a in sorted(acc.items(), key=lambda kv: order.get(kv[0], 99))
    ]


def summarise(records: list[dict], labels: dict[str, dict], classes: dict[str, str]) -> list[dict]:
    """One row per split (C.SPLITS order): episodes, successes, retrieved_same_task,
    retrieved_same_class, state_filtered (episodes whose retrieval was restricted by the robot's
    state). `classes` gives each episode object's class (catalog_classes; an object it lacks,
    a user object, never counts as the same class). Episodes without retrieval (oracle goals,
    policies) are not counted."""
    acc: dict[str, dict] = defaultdict(
        lambda: {"episodes": 0, "successes": 0, "same_task": 0, "same_class": 0, "filtered": 0}
    )
    for r in records:
        extra = r.get("extra", {})
        name = (r.get("retrieved") or {}).get("name", "")
        if extra.get("goal") != "retrieved" or name not in labels:
            continue
        a = acc[extra.get("split", "?")]
        demo = labels[name]
        a["episodes"] += 1
        # The task's verdict where the simulator judged it, else the runtime's outcome.
        a["successes"] += int(bool(extra.get("task_success", r.get("success"))))
        a["same_task"] += int(demo["task"] == extra.get("task"))
        a["same_class"] += int(demo["object_class"] == classes.get(r.get("object", ""), None))
        state = extra.get("retrieval_state") or {}
        a["filtered"] += int(state.get("demos", 0) < state.get("of", 0))
    return by_split(acc)


def catalog_heights(catalog_seed: int = 0) -> dict[str, float]:
    """{object name: its bottleneck's height above the object's base, m} of the catalog."""
    from rarbot.sim.catalog import catalog_objects

    return {o.name: float(o.bottleneck_in_object.z) for o in catalog_objects(catalog_seed)}


HEIGHT_EDGES = (0.02, 0.05)  # m: the rows of by_height


def by_height(
    records: list[dict],
    labels: dict[str, dict],
    heights: dict[str, float],
    task: str | None = None,
    edges: tuple[float, ...] = HEIGHT_EDGES,
) -> list[dict]:
    """Unseen objects' episodes that retrieved their own task (of `task` only, if given), one row
    per band of |own bottleneck height - retrieved demonstration object's| (`edges`, m):
    {band, episodes, successes}. Objects the catalog lacks (user objects) are left out."""
    names = [f"under {100 * edges[0]:g} cm"]
    names += [f"{100 * a:g}-{100 * b:g} cm" for a, b in zip(edges[:-1], edges[1:], strict=True)]
    names.append(f"{100 * edges[-1]:g} cm or more")
    acc = [{"band": n, "episodes": 0, "successes": 0} for n in names]
    for r in records:
        extra = r.get("extra", {})
        demo = labels.get((r.get("retrieved") or {}).get("name", ""))
        if extra.get("goal") != "retrieved" or demo is None or extra.get("split") == "train":
            continue
        if demo["task"] != extra.get("task") or (task and extra.get("task") != task):
            continue
        own, theirs = heights.get(r.get("object", "")), heights.get(demo["object_id"])
        if own is None or theirs is None:
            continue
        band = sum(abs(own - theirs) >= e for e in edges)
        acc[band]["episodes"] += 1
        acc[band]["successes"] += int(bool(extra.get("task_success", r.get("success"))))
    return acc


CAUSES = ("another_task", "not_converged", "replay_failed")


def causes(records: list[dict], labels: dict[str, dict]) -> list[dict]:
    """One row per split (C.SPLITS order): {split, episodes, failures, another_task,
    not_converged, replay_failed}. A failure is counted under the first cause that explains it:
    a wrong task fails whatever alignment does, and a replay is only judged after alignment
    converged. Episodes without retrieval are not counted, as in summarise."""
    acc: dict[str, dict] = defaultdict(
        lambda: {"episodes": 0, "failures": 0, **{c: 0 for c in CAUSES}}
    )
    for r in records:
        extra = r.get("extra", {})
        demo = labels.get((r.get("retrieved") or {}).get("name", ""))
        if extra.get("goal") != "retrieved" or demo is None:
            continue
        a = acc[extra.get("split", "?")]
        a["episodes"] += 1
        if extra.get("task_success", r.get("success")):
            continue
        a["failures"] += 1
        if demo["task"] != extra.get("task"):
            a["another_task"] += 1
        elif not r.get("aligned"):
            a["not_converged"] += 1
        else:
            a["replay_failed"] += 1
    return by_split(acc)


def causes_markdown(rows: list[dict]) -> str:
    lines = [
        "| split | episodes | failures | another task retrieved | right task, not converged "
        "| converged, the replay failed |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        counts = " | ".join(str(r[c]) for c in CAUSES)
        lines.append(f"| {r['split']} | {r['episodes']} | {r['failures']} | {counts} |")
    return "\n".join(lines)


def height_markdown(rows: list[dict]) -> str:
    lines = ["| bottleneck height, own - retrieved | episodes | success |", "|---|---|---|"]
    for r in rows:
        n = r["episodes"]
        rate = f"{r['successes'] / n:.2f}" if n else "-"
        lines.append(f"| {r['band']} | {n} | {rate} |")
    return "\n".join(lines)


def markdown(rows: list[dict]) -> str:
    lines = [
        "| split | episodes | success | retrieved same task | retrieved same class |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        n = r["episodes"]
        lines.append(
            f"| {r['split']} | {n} | {r['successes'] / n:.2f} | {r['same_task']}/{n} | "
            f"{r['same_class']}/{n} |"
        )
    return "\n".join(lines)


def read_records(path: str | Path) -> list[dict]:
    out = []
    with open(path) as f:
        for i, line in enumerate(f, 1):
            if line.strip():
                try:
                    out.append(json.loads(line))
                except json.JSONDecodeError as exc:
                    raise ValueError(f"{path}:{i}: not a JSON episode record: {exc}") from exc
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--records", required=True, help="episodes.jsonl of rarbot-deploy / demo")
    p.add_argument("--buffer", required=True, help="the memory buffer the episodes retrieved from")
    p.add_argument("--catalog-seed", type=int, default=0, help="the catalog the episodes ran on")
    p.add_argument(
        "--by-height",
        action="store_true",
        help="also: unseen objects' right-task episodes by bottleneck height difference",
    )
    p.add_argument("--task", default=None, help="--by-height: only this task's episodes")
    p.add_argument(
        "--causes",
        action="store_true",
        help="also: each split's failures by cause (another task, not converged, replay failed)",
    )
    args = p.parse_args(argv)
    records, labels = read_records(args.records), demo_labels(args.buffer)
    print(markdown(summarise(records, labels, catalog_classes(args.catalog_seed))))
    if args.by_height:
        heights = catalog_heights(args.catalog_seed)
        print()
        print(height_markdown(by_height(records, labels, heights, args.task)))
    if args.causes:
        print()
        print(causes_markdown(causes(records, labels)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
