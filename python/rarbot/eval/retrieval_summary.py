"""What retrieval picked, per split: how often the retrieved demonstration is of the episode's
task and of its object's class, beside success (the columns of docs/results.md).

    python -m rarbot.eval.retrieval_summary --records out/demo/episodes.jsonl \
        --buffer out/demo/buffer

A wrong task cannot succeed by replay: a grasp replayed while holding a cup pours nothing. The
table says how many failures retrieval explains before alignment is looked at."""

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
    order = {s: i for i, s in enumerate(C.SPLITS)}
    return [
        {"split": split, **a}
        for split, a in sorted(acc.items(), key=lambda kv: order.get(kv[0], 99))
    ]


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
    args = p.parse_args(argv)
    rows = summarise(
        read_records(args.records), demo_labels(args.buffer), catalog_classes(args.catalog_seed)
    )
    print(markdown(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
