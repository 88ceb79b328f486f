"""Retrieval accuracy (paper Sec. IV-E, Fig. 5): every observation of an unseen object is a
query against the memory buffer of training demonstrations; a query is correct when the
retrieved demonstration's object class equals the query's. Accuracy per encoder with a Wilson
95% interval; for inter-class objects (no same-class demo exists) the retrieved classes as a
confusion table. Observations of one object are correlated, so the interval (which assumes
independent queries) is optimistic; the per-object accuracy in the CSV shows the spread."""

from __future__ import annotations

import csv
import math
from collections import Counter, defaultdict
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from rarbot.retrieval.features import compute_features, demo_images, entry_name, extract_features
from rarbot.retrieval.index import FeatureIndex
from rarbot.retrieval.registry import Encoder, build_encoder, get_spec


@dataclass(frozen=True)
class QueryResult:
    encoder: str
    query_demo: str
    query_object: str
    query_class: str
    query_split: str
    query_obs: int
    retrieved_demo: str
    retrieved_object: str
    retrieved_class: str
    retrieved_obs: int
    score: float
    query_task: str = ""
    retrieved_task: str = ""

    @property
    def correct(self) -> bool:
        return self.query_class == self.retrieved_class

    @property
    def same_task(self) -> bool:
        return bool(self.query_task) and self.query_task == self.retrieved_task


@dataclass(frozen=True)
class Accuracy:
    encoder: str
    split: str
    n: int
    correct: int
    accuracy: float
    ci_low: float
    ci_high: float
    objects: int
    object_accuracy_min: float
    object_accuracy_max: float
    weights: str = ""  # "random-init", "none" (no weights needed), a bundled label or a file name
    # "class": the retrieved demo's object is of the query's class (paper Fig. 5, intra-class);
    # "task": its task is the query object's task (inter-class queries, whose class has no demo:
    # a banana that retrieves a lying bottle's grasp is a useful retrieval).
    criterion: str = "class"


def wilson_interval(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, centre - half), min(1.0, centre + half))


def _entries(buffer) -> dict[str, object]:
    return {entry_name(e): e for e in buffer.entries}


def evaluate_encoder(
    encoder: Encoder,
    memory,
    queries,
    batch_size: int = 32,
    progress: bool = True,
    cache: bool = True,
) -> list[QueryResult]:
    """One QueryResult per alignment observation of every demonstration in `queries`."""
    if cache:
        extract_features(memory, encoder, batch_size=batch_size, progress=progress)
        index = FeatureIndex.from_buffer(memory, encoder.name, encoder.weights_hash)
    else:
        index = FeatureIndex(
            encoder.name,
            encoder.weights_hash,
            compute_features(memory, encoder, batch_size=batch_size, progress=progress),
        )
    mem = _entries(memory)
    if cache:  # the query buffer keeps its features too, so re-runs (the notebook) are fast
        extract_features(queries, encoder, batch_size=batch_size, progress=progress)
        qfeats = queries.read_features(encoder.name, encoder.weights_hash)
    else:
        qfeats = compute_features(queries, encoder, batch_size=batch_size, progress=progress)
    results = []
    for qname, entry in _entries(queries).items():
        obs, _ = qfeats[qname]
        for i, hit in enumerate(index.retrieve(obs, encoder.name, encoder.weights_hash)):
            r = mem[hit.demo]
            results.append(
                QueryResult(
                    encoder.name,
                    qname,
                    str(entry.object_id),
                    str(entry.object_class),
                    str(entry.split),
                    i,
                    hit.demo,
                    str(r.object_id),
                    str(r.object_class),
                    hit.obs_index,
                    hit.score,
                    str(entry.task),
                    str(r.task),
                )
            )
    return results


def accuracy(results: list[QueryResult], memory_classes: set[str]) -> list[Accuracy]:
    """Same-class accuracy per split, over the queries whose class exists in the memory buffer."""
    rs = [r for r in results if r.query_class in memory_classes]
    return _accuracy_by_split(rs, lambda r: r.correct, "class")


def task_accuracy(results: list[QueryResult], memory_classes: set[str]) -> list[Accuracy]:
    """Same-task accuracy per split, over the queries whose class has no demonstration."""
    rs = [r for r in results if r.query_class not in memory_classes and r.query_task]
    return _accuracy_by_split(rs, lambda r: r.same_task, "task")


def _accuracy_by_split(results: list[QueryResult], hit, criterion: str) -> list[Accuracy]:
    out = []
    by_split: dict[str, list[QueryResult]] = defaultdict(list)
    for r in results:
        by_split[r.query_split].append(r)
    for split, rs in sorted(by_split.items()):
        k = sum(hit(r) for r in rs)
        lo, hi = wilson_interval(k, len(rs))
        per_obj: dict[str, list[bool]] = defaultdict(list)
        for r in rs:
            per_obj[r.query_object].append(hit(r))
        accs = [float(np.mean(v)) for v in per_obj.values()]
        out.append(
            Accuracy(
                rs[0].encoder,
                split,
                len(rs),
                k,
                k / len(rs),
                lo,
                hi,
                len(per_obj),
                min(accs),
                max(accs),
                criterion=criterion,
            )
        )
    return out


def confusion(results: list[QueryResult]) -> dict[str, Counter]:
    """{query class: Counter(retrieved class -> count)}."""
    table: dict[str, Counter] = defaultdict(Counter)
    for r in results:
        table[r.query_class][r.retrieved_class] += 1
    return dict(table)


def write_csv(path: Path, rows: list) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    dicts = [
        asdict(r) | ({"correct": r.correct} if isinstance(r, QueryResult) else {}) for r in rows
    ]
    with open(path, "w", newline="") as f:
        if not dicts:
            return
        w = csv.DictWriter(f, fieldnames=list(dicts[0]))
        w.writeheader()
        w.writerows(dicts)


def write_confusion_csv(path: Path, results: list[QueryResult]) -> None:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["encoder", "query_class", "retrieved_class", "count"])
        by_enc: dict[str, list[QueryResult]] = defaultdict(list)
        for r in results:
            by_enc[r.encoder].append(r)
        for enc, rs in by_enc.items():
            for qc, counter in sorted(confusion(rs).items()):
                for rc, n in counter.most_common():
                    w.writerow([enc, qc, rc, n])


def plot_accuracy(path: Path, accs: list[Accuracy], split: str = "intra") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [a for a in accs if a.split == split] or accs
    fig, ax = plt.subplots(figsize=(1.2 + 1.1 * len(rows), 3.6), dpi=120)
    x = np.arange(len(rows))
    acc = np.array([a.accuracy for a in rows])
    err = np.clip(
        np.array([[a.accuracy - a.ci_low for a in rows], [a.ci_high - a.accuracy for a in rows]]),
        0.0,
        None,
    )  # the interval holds the estimate; clip float rounding at 0 or 1
    ax.bar(x, acc, yerr=err, capsize=4, color="#4C72B0")
    labels = [f"{a.encoder}\n({a.weights})" if a.weights else a.encoder for a in rows]
    ax.set_xticks(x, labels, rotation=30, ha="right", fontsize=7)
    ax.set_ylim(0, 1)
    ax.set_ylabel(f"same-{rows[0].criterion if rows else 'class'} retrieval accuracy")
    ax.set_title(f"{rows[0].split} queries, Wilson 95% CI" if rows else "", fontsize=9)
    for xi, a in zip(x, rows, strict=False):
        ax.text(xi, 0.03, f"{a.accuracy:.2f}\nn={a.n}", ha="center", fontsize=7, color="white")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def plot_gallery(
    path: Path, results: dict[str, list[QueryResult]], memory, queries, per_encoder: int = 4
) -> None:
    """Rows: encoders; pairs of columns: query observation -> retrieved observation."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    encs = list(results)
    fig, axes = plt.subplots(
        len(encs),
        2 * per_encoder,
        figsize=(2 * per_encoder * 1.3, 1.5 * len(encs)),
        dpi=110,
        squeeze=False,
    )
    cache: dict[tuple[int, str], tuple] = {}

    def image(buf, name: str, obs: int) -> np.ndarray:
        key = (id(buf), name)
        if key not in cache:
            cache[key] = demo_images(buf, name)
        o_rgb, _, b_rgb, _ = cache[key]
        return b_rgb if obs < 0 else o_rgb[obs]

    for row, enc in enumerate(encs):
        rs = results[enc]
        picks = (
            [rs[i] for i in np.linspace(0, len(rs) - 1, min(per_encoder, len(rs))).astype(int)]
            if rs
            else []
        )
        for j in range(per_encoder):
            for c in range(2):
                ax = axes[row, 2 * j + c]
                ax.axis("off")
                if j >= len(picks):
                    continue
                r = picks[j]
                if c == 0:
                    ax.imshow(image(queries, r.query_demo, r.query_obs))
                    ax.set_title(f"{r.query_class}", fontsize=7)
                else:
                    ax.imshow(image(memory, r.retrieved_demo, r.retrieved_obs))
                    ax.set_title(
                        f"-> {r.retrieved_class} {r.score:.2f}",
                        fontsize=7,
                        color="green" if r.correct else "red",
                    )
        axes[row, 0].text(
            -0.1,
            0.5,
            enc,
            transform=axes[row, 0].transAxes,
            rotation=90,
            ha="right",
            va="center",
            fontsize=8,
        )
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def run_evaluation(
    memory,
    queries,
    encoders: list[str],
    out_dir: Path,
    weights: dict[str, str | None] | None = None,
    tiny: bool = False,
    batch_size: int = 32,
    progress: bool = True,
) -> tuple[list[Accuracy], dict[str, list[QueryResult]]]:
    """Evaluates each encoder; writes retrieval_accuracy.csv, queries.csv, confusion.csv,
    retrieval_accuracy.png and retrieval_gallery.png under out_dir."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    weights = weights or {}
    memory_classes = {str(e.object_class) for e in memory.entries}
    accs: list[Accuracy] = []
    results: dict[str, list[QueryResult]] = {}
    for name in encoders:
        w = weights.get(name)
        enc = build_encoder(name, weights=w, tiny=tiny)
        spec = get_spec(name)
        label = (
            Path(str(w)).name
            if w
            else (spec.bundled or ("random-init" if spec.needs_weights else "none"))
        )
        rs = evaluate_encoder(enc, memory, queries, batch_size=batch_size, progress=progress)
        results[name] = rs
        found = accuracy(rs, memory_classes) + task_accuracy(rs, memory_classes)
        accs += [replace(a, weights=label) for a in found]
    write_csv(out_dir / "retrieval_accuracy.csv", accs)
    write_csv(out_dir / "queries.csv", [r for rs in results.values() for r in rs])
    write_confusion_csv(out_dir / "confusion.csv", [r for rs in results.values() for r in rs])
    if accs:
        plot_accuracy(out_dir / "retrieval_accuracy.png", accs)
    plot_gallery(out_dir / "retrieval_gallery.png", results, memory, queries)
    return accs, results
