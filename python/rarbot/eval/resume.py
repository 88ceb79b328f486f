"""Resuming a protocol run: which objects' episodes a records file already holds, and whether
they came from the same configuration.

Beside `episodes.jsonl` the run writes `episodes.run.json`: the configuration (every EvalConfig
field) and a signature of the memory's and models' files (name, size, modification time), so a
rerun with another model, memory, seed or retrieval setting is refused instead of mixing two
runs' episodes. A run is resumed per object: an object whose N episodes are not all recorded
(a kill mid-object) is dropped from the file and run again."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from pathlib import Path
from typing import Any

RUN_FILE_SUFFIX = ".run.json"
SCHEMA = "rarbot.eval.run"
_HOW = ("intra_op_threads", "handle_sigint")  # RuntimeSettings fields left out of describe()


def run_file(records_path: Path) -> Path:
    return records_path.with_name(records_path.stem + RUN_FILE_SUFFIX)


def _files(path: Path | None) -> list | None:
    """The top-level files of a model or memory directory: (name, size, mtime_ns)."""
    if path is None:
        return None
    path = Path(path)
    if path.is_file():
        st = path.stat()
        return [[path.name, st.st_size, st.st_mtime_ns]]
    if not path.is_dir():
        return []
    out = []
    for child in sorted(path.iterdir()):
        if child.is_file():
            st = child.stat()
            out.append([child.name, st.st_size, st.st_mtime_ns])
    return out


def describe(config: Any) -> dict:
    """What a run's episodes depend on: the configuration and its files' signatures."""
    cfg = json.loads(json.dumps(dataclasses.asdict(config), default=str))
    # how the episodes are run, not what they are: a run started in one process resumes on Ray
    for name in _HOW:
        cfg["runtime"].pop(name, None)
    files = {
        name: _files(getattr(config, name))
        for name in ("buffer", "align_model", "encoder_model", "policy_model")
    }
    return {"schema": SCHEMA, "config": cfg, "files": files}


def fingerprint(config: Any) -> str:
    return hashlib.sha256(json.dumps(describe(config), sort_keys=True).encode()).hexdigest()[:16]


def _first_difference(old: Any, new: Any, path: str = "") -> tuple[str, Any, Any] | None:
    if isinstance(old, dict) and isinstance(new, dict):
        for key in sorted(set(old) | set(new)):
            diff = _first_difference(old.get(key), new.get(key), f"{path}.{key}" if path else key)
            if diff:
                return diff
        return None
    return None if old == new else (path, old, new)


def append_lines(out: Any, rows: list[dict]) -> None:
    """Appends rows to an open JSON-lines file and makes them durable before returning: a kill
    afterwards loses nothing already handed over (rarbot eval's records, the experiments' rows)."""
    for row in rows:
        out.write(json.dumps(row) + "\n")
    out.flush()
    os.fsync(out.fileno())


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def start(config: Any, records_path: Path, specs: list, resume: bool) -> dict[int, list[dict]]:
    """Prepares records_path for a run of `config` over `specs`; returns the records already
    there by object rank (the complete objects only, resume), else starts the file afresh.
    ValueError, naming the file and field, when the recorded run is another configuration or
    the file holds episodes this run would not have."""
    from rarbot.eval.protocol import episode_seed

    desc = describe(config)
    side = run_file(records_path)
    if not resume or not records_path.exists():
        _write_atomic(side, json.dumps(desc, indent=1, sort_keys=True) + "\n")
        _write_atomic(records_path, "")
        return {}
    if not side.exists():
        raise ValueError(
            f"{records_path}: holds episodes but no {side.name} says which run wrote them "
            "(expected one to resume; --fresh starts over, or pass another --out)"
        )
    try:
        old = json.loads(side.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{side}: not JSON ({exc}); --fresh starts over") from None
    diff = _first_difference(old, desc)
    if diff:
        field, was, now = diff
        raise ValueError(
            f"{side}: field '{field}': the recorded run has {was!r}, this one {now!r} "
            "(expected the same to resume; --fresh starts over, or pass another --out)"
        )
    n = config.episodes
    by_rank: dict[int, dict[int, dict]] = {}
    for lineno, line in enumerate(records_path.read_text().splitlines(), 1):
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            continue  # a line cut short by a kill: its object runs again
        index = rec.get("episode")
        rank = index // n if isinstance(index, int) and index >= 0 else -1
        if not 0 <= rank < len(specs) or rec.get("object") != specs[rank].name:
            raise ValueError(
                f"{records_path}:{lineno}: field 'episode' = {index!r} (object "
                f"{rec.get('object')!r}) is not an episode of this run (expected 0.."
                f"{len(specs) * n - 1}, episode k on object k // {n} of the run's list)"
            )
        if rec.get("seed") != episode_seed(config.seed, index):
            raise ValueError(
                f"{records_path}:{lineno}: field 'seed' = {rec.get('seed')!r}: expected "
                f"{episode_seed(config.seed, index)} for episode {index}"
            )
        by_rank.setdefault(rank, {})[index] = rec
    done = {rank: [eps[i] for i in sorted(eps)] for rank, eps in by_rank.items() if len(eps) == n}
    kept = "".join(json.dumps(rec) + "\n" for rank in sorted(done) for rec in done[rank])
    _write_atomic(records_path, kept)
    return done
