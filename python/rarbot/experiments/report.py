"""Tables shared by the experiments' reports: success rates with Wilson 95% intervals, grouped
by any row fields, written as CSV and Markdown."""

from __future__ import annotations

import csv
from collections.abc import Iterable
from pathlib import Path

from rarbot.retrieval.evaluate import wilson_interval


def rates(rows: Iterable[dict], by: tuple[str, ...]) -> list[dict]:
    """One entry per distinct value of `by` (first-seen order): episodes, successes, rate, CI."""
    groups: dict[tuple, list[bool]] = {}
    for r in rows:
        groups.setdefault(tuple(r[k] for k in by), []).append(bool(r["success"]))
    out = []
    for key, succ in groups.items():
        n, k = len(succ), sum(succ)
        lo, hi = wilson_interval(k, n)
        out.append(
            {
                **dict(zip(by, key, strict=True)),
                "episodes": n,
                "successes": k,
                "rate": k / n,
                "ci_low": lo,
                "ci_high": hi,
            }
        )
    return out


def write_csv(path: Path, entries: list[dict]) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        if not entries:
            return path
        fields = list(dict.fromkeys(k for e in entries for k in e))  # union, first-seen order
        w = csv.DictWriter(f, fieldnames=fields, restval="")
        w.writeheader()
        for e in entries:
            w.writerow({k: round(v, 4) if isinstance(v, float) else v for k, v in e.items()})
    return path


def markdown_table(header: list[str], lines: list[list[object]]) -> str:
    fmt = lambda v: f"{v:.2f}" if isinstance(v, float) else str(v)  # noqa: E731
    out = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    out += ["| " + " | ".join(fmt(v) for v in line) + " |" for line in lines]
    return "\n".join(out)
