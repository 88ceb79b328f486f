"""Digest checks of the official weight files, at download and at every load.

How a file is checked depends on what its authors publish (registry.WEIGHTS):

- a full sha256 (CLIP ViT-B/32: OpenAI puts it in the URL): the file must have that digest;
- only a prefix (torchvision's ResNet-50: 8 hex digits in the file name): the file must start
  with it, and its full digest is locked as below (32 bits alone would not notice much);
- nothing (DINO, DINOv2, R3M): the full digest is locked.

Locked means: recorded at the first download (`rarbot weights fetch NAME`), or at the first use
of a file the user put in place by hand, in `<weights dir>/weights.lock.json`

    {"dino_vits16": {"file": "dino_deitsmall16_pretrain.pth", "sha256": "...",
                     "source": "https://...", "recorded_at": "2026-12-17T18:00:00+00:00"}, ...}

and compared with the file at every load. A mismatch raises WeightsDigestError naming the file,
the recorded and the actual digest; `rarbot weights fetch NAME --relock` accepts the file on
disk as the new one, `--force` downloads it again (a download that differs from the lock is
refused unless `--relock` is given too, so a file changed upstream is noticed, not trusted).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import warnings
from collections.abc import Iterator
from dataclasses import asdict, dataclass
from datetime import datetime, timezone
from pathlib import Path

from rarbot.weights.hashing import sha256_file
from rarbot.weights.registry import (
    WEIGHTS,
    WeightsError,
    WeightsFile,
    get_weights_file,
    local_path,
    weights_dir,
)

LOCK_NAME = "weights.lock.json"
SOURCE_FOUND = "found in the weights directory at first use (not downloaded by rarbot)"
SOURCE_RELOCK = "accepted by `rarbot weights fetch --relock` (the file then on disk)"


class WeightsDigestError(WeightsError):
    """A weight file's sha256 differs from the published or the recorded one."""

    def __init__(self, message: str, path: Path, expected: str, actual: str):
        super().__init__(message)
        self.path, self.expected, self.actual = path, expected, actual


@dataclass(frozen=True)
class LockEntry:
    file: str  # the file name under the weights directory
    sha256: str
    source: str  # the URL it was downloaded from, or how it was accepted
    recorded_at: str  # ISO 8601, UTC


def check_kind(w: WeightsFile) -> str:
    """ "published sha256", "published prefix + lock" or "lock": what a load compares with."""
    if w.sha256 is not None:
        return "published sha256"
    return "published prefix + lock" if w.sha256_prefix is not None else "lock"


def is_locked(w: WeightsFile) -> bool:
    return w.sha256 is None


def lock_path() -> Path:
    return weights_dir() / LOCK_NAME


def read_lock(path: Path | None = None) -> dict[str, LockEntry]:
    """The lock's entries ({} when there is no lock file); WeightsError naming the file and the
    entry when it is not a lock."""
    path = path or lock_path()
    try:
        raw = json.loads(path.read_text())
    except FileNotFoundError:
        return {}
    except (OSError, ValueError) as exc:
        raise WeightsError(
            f"{path}: not a readable weights lock ({exc}); fix or delete it (the digests are "
            "then recorded again at the next use of each file)"
        ) from exc
    if not isinstance(raw, dict):
        raise WeightsError(f"{path}: expected a JSON object of name -> entry, got {type(raw)}")
    entries = {}
    for name, e in raw.items():
        fields = ("file", "sha256", "source", "recorded_at")
        if not isinstance(e, dict) or not all(isinstance(e.get(f), str) for f in fields):
            raise WeightsError(
                f"{path}: entry {name!r} must be an object with string fields "
                f"{', '.join(fields)}; got {e!r}"
            )
        entries[name] = LockEntry(**{f: e[f] for f in fields})
    return entries


@contextlib.contextmanager
def _locked_dir(directory: Path) -> Iterator[None]:
    """Serialises read-modify-write of the lock between processes (flock on the directory)."""
    fd = os.open(directory, os.O_RDONLY | os.O_DIRECTORY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the flock


def record(name: str, digest: str, source: str) -> LockEntry:
    """Records (or replaces) the entry of `name`, atomically; returns it."""
    w = get_weights_file(name)
    path = lock_path()
    path.parent.mkdir(parents=True, exist_ok=True)
    entry = LockEntry(
        w.filename, digest, source, datetime.now(timezone.utc).isoformat(timespec="seconds")
    )
    with _locked_dir(path.parent):
        entries = read_lock(path)
        entries[name] = entry
        tmp = path.with_name(f".{LOCK_NAME}.tmp-{os.getpid()}")
        try:
            with open(tmp, "w") as f:
                json.dump({k: asdict(v) for k, v in sorted(entries.items())}, f, indent=2)
                f.write("\n")
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
        finally:
            tmp.unlink(missing_ok=True)
    return entry


def check_published(w: WeightsFile, path: Path, digest: str) -> None:
    """WeightsDigestError unless `digest` agrees with what the authors publish for `w`."""
    if w.sha256 is not None and digest != w.sha256.lower():
        raise WeightsDigestError(
            f"{path}: sha256 {digest} is not the published {w.sha256} of {w.name!r} ({w.url}): "
            f"the file is corrupt or not the official one; download it again with "
            f"`rarbot weights fetch {w.name} --force`",
            path,
            w.sha256,
            digest,
        )
    if w.sha256_prefix is not None and not digest.startswith(w.sha256_prefix.lower()):
        raise WeightsDigestError(
            f"{path}: sha256 {digest} does not start with the published prefix "
            f"{w.sha256_prefix} of {w.name!r} ({w.filename}): the file is corrupt or not the "
            f"official one; download it again with `rarbot weights fetch {w.name} --force`",
            path,
            w.sha256_prefix,
            digest,
        )


def locked_entry(w: WeightsFile) -> LockEntry | None:
    """The lock's entry for `w`'s current file name (an entry of another file name is stale)."""
    e = read_lock().get(w.name)
    return e if e is not None and e.file == w.filename else None


def verify(name: str, path: Path | None = None) -> str:
    """Checks the official file `name` (at `path`, default its place in the weights directory)
    against the published digest and/or the lock, recording it in the lock at its first use;
    returns its sha256. Raises WeightsDigestError on a mismatch."""
    w = get_weights_file(name)
    path = Path(path) if path is not None else local_path(name)
    digest = sha256_file(path)
    check_published(w, path, digest)
    if not is_locked(w):
        return digest
    entry = locked_entry(w)
    if entry is None:
        try:
            record(name, digest, SOURCE_FOUND)
        except OSError as exc:  # a read-only weights directory: usable, but not locked
            warnings.warn(
                f"{path}: could not record its sha256 {digest} in {lock_path()} ({exc}); "
                "later changes to the file will not be noticed",
                stacklevel=2,
            )
        return digest
    if entry.sha256 != digest:
        raise WeightsDigestError(
            f"{path}: sha256 {digest} differs from the {entry.sha256} recorded for {name!r} in "
            f"{lock_path()} on {entry.recorded_at} (source: {entry.source}). The file changed "
            f"since: a corrupt copy, or another file put in its place. Download it again with "
            f"`rarbot weights fetch {name} --force`, or accept the file now on disk with "
            f"`rarbot weights fetch {name} --relock`",
            path,
            entry.sha256,
            digest,
        )
    return digest


def relock(name: str) -> str:
    """Accepts the file now on disk as `name`'s (after the published checks); returns its sha256."""
    w = get_weights_file(name)
    path = local_path(name)
    if not path.is_file():
        raise WeightsError(f"{path}: no file to relock; `rarbot weights fetch {name}` fetches it")
    digest = sha256_file(path)
    check_published(w, path, digest)
    if is_locked(w):
        record(name, digest, SOURCE_RELOCK)
    return digest


def official_name_of(path: str | Path) -> str | None:
    """The registry name whose place in the weights directory `path` is, else None (a file the
    user passes by path elsewhere is theirs: its digest goes into the manifests, unchecked)."""
    try:
        p = Path(path).expanduser().resolve()
    except OSError:
        return None
    for name in WEIGHTS:
        if local_path(name).expanduser().resolve() == p:
            return name
    return None
