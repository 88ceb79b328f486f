"""manifest.json: the list of demonstrations of a buffer, replaced atomically on every append."""

from __future__ import annotations

import json
import re
from dataclasses import asdict, dataclass
from pathlib import Path

from rarbot import constants as C
from rarbot.buffer.atomic import atomic_write_bytes
from rarbot.buffer.errors import (
    BufferIOError,
    BufferNotFoundError,
    ManifestError,
    SchemaVersionError,
)

DEMO_NAME_RE = re.compile(r"^demo_(\d{5,})$")


@dataclass(frozen=True)
class DemoEntry:
    """One demonstration as listed by the manifest."""

    name: str
    file: str
    object_id: str
    object_class: str
    task: str
    split: str
    num_observations: int
    image_height: int
    image_width: int
    sha256: str

    @property
    def image_size(self) -> tuple[int, int]:
        return self.image_height, self.image_width

    def to_json(self) -> dict:
        return {
            C.ENTRY_NAME: self.name,
            C.ENTRY_FILE: self.file,
            C.ENTRY_OBJECT_ID: self.object_id,
            C.ENTRY_OBJECT_CLASS: self.object_class,
            C.ENTRY_TASK: self.task,
            C.ENTRY_SPLIT: self.split,
            C.ENTRY_NUM_OBSERVATIONS: self.num_observations,
            C.ENTRY_IMAGE_HEIGHT: self.image_height,
            C.ENTRY_IMAGE_WIDTH: self.image_width,
            C.ENTRY_SHA256: self.sha256,
        }


_STR_FIELDS = (
    C.ENTRY_NAME,
    C.ENTRY_FILE,
    C.ENTRY_OBJECT_ID,
    C.ENTRY_OBJECT_CLASS,
    C.ENTRY_TASK,
    C.ENTRY_SPLIT,
    C.ENTRY_SHA256,
)
_INT_FIELDS = (C.ENTRY_NUM_OBSERVATIONS, C.ENTRY_IMAGE_HEIGHT, C.ENTRY_IMAGE_WIDTH)
assert set(_STR_FIELDS + _INT_FIELDS) == set(asdict(DemoEntry("", "", "", "", "", "", 0, 0, 0, "")))


def demo_index(name: str) -> int | None:
    m = DEMO_NAME_RE.match(name)
    return int(m.group(1)) if m else None


def _entry(path: Path, i: int, raw: object) -> DemoEntry:
    where = f"{C.MANIFEST_DEMOS}[{i}]"
    if not isinstance(raw, dict):
        raise ManifestError(path, where, "a JSON object", type(raw).__name__)
    values = {}
    for key in _STR_FIELDS:
        v = raw.get(key)
        if not isinstance(v, str) or not v:
            raise ManifestError(path, f"{where}.{key}", "a non-empty string", repr(v))
        values[key] = v
    for key in _INT_FIELDS:
        v = raw.get(key)
        if not isinstance(v, int) or isinstance(v, bool) or v < 0:
            raise ManifestError(path, f"{where}.{key}", "a non-negative integer", repr(v))
        values[key] = v
    e = DemoEntry(**values)
    if demo_index(e.name) is None:
        raise ManifestError(path, f"{where}.{C.ENTRY_NAME}", "demo_<5+ digits>", repr(e.name))
    if e.file != e.name + C.DEMO_SUFFIX:
        raise ManifestError(
            path, f"{where}.{C.ENTRY_FILE}", repr(e.name + C.DEMO_SUFFIX), repr(e.file)
        )
    if not re.fullmatch(r"[0-9a-f]{64}", e.sha256):
        raise ManifestError(
            path, f"{where}.{C.ENTRY_SHA256}", "64 lowercase hex digits", repr(e.sha256)
        )
    return e


def read_manifest(directory: Path) -> list[DemoEntry]:
    path = directory / C.MANIFEST_NAME
    try:
        text = path.read_bytes()
    except FileNotFoundError as exc:
        raise BufferNotFoundError(
            path, "file", "a buffer manifest (create the buffer first)", "missing"
        ) from exc
    except OSError as exc:
        raise BufferIOError(path, "file", "a readable manifest", exc) from exc
    try:
        doc = json.loads(text)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ManifestError(path, "file", "valid JSON", exc) from exc
    if not isinstance(doc, dict):
        raise ManifestError(path, "file", "a JSON object", type(doc).__name__)
    if doc.get(C.MANIFEST_FORMAT) != C.BUFFER_FORMAT:
        raise ManifestError(
            path, C.MANIFEST_FORMAT, repr(C.BUFFER_FORMAT), repr(doc.get(C.MANIFEST_FORMAT))
        )
    version = doc.get(C.MANIFEST_SCHEMA_VERSION)
    if version != C.BUFFER_SCHEMA_VERSION:
        raise SchemaVersionError(
            path, C.MANIFEST_SCHEMA_VERSION, str(C.BUFFER_SCHEMA_VERSION), repr(version)
        )
    demos = doc.get(C.MANIFEST_DEMOS)
    if not isinstance(demos, list):
        raise ManifestError(path, C.MANIFEST_DEMOS, "a JSON list", type(demos).__name__)
    entries = [_entry(path, i, raw) for i, raw in enumerate(demos)]
    seen: set[str] = set()
    for i, e in enumerate(entries):
        if e.name in seen:
            raise ManifestError(
                path, f"{C.MANIFEST_DEMOS}[{i}].{C.ENTRY_NAME}", "unique names", f"{e.name} twice"
            )
        seen.add(e.name)
    return entries


def write_manifest(directory: Path, entries: list[DemoEntry]) -> None:
    doc = {
        C.MANIFEST_FORMAT: C.BUFFER_FORMAT,
        C.MANIFEST_SCHEMA_VERSION: C.BUFFER_SCHEMA_VERSION,
        C.MANIFEST_DEMOS: [e.to_json() for e in entries],
    }
    atomic_write_bytes(directory / C.MANIFEST_NAME, (json.dumps(doc, indent=1) + "\n").encode())
