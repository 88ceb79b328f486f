"""Convex decomposition of a user object's mesh (docs/objects.md#concave-meshes).

MuJoCo collides every mesh as its convex hull, so a concave mesh (a bowl, a tray, a mug's
handle) collides as a solid. ``decompose_spec`` runs CoACD (``coacd``) on the mesh of a spec
(loaded with ``trimesh``), writes each convex part as an OBJ into ``<spec stem>.parts/`` beside
the spec with a ``parts.json`` manifest, and sets the spec's ``collision_parts`` to that
directory. The C++ loader (``LoadUserObject``, cpp/src/sim/catalog.cc) then gives the object
the mesh as a visual without contacts and one colliding geom per part; it refuses parts made
from another version of the mesh (``source_sha256``).

parts.json: ``{"schema": "rarbot.collision_parts", "source": <mesh file name>, "source_sha256":
<sha256 of the mesh file>, "threshold": <CoACD concavity>, "max_parts": <N or null>, "parts":
[{"file": "part_000.obj", "volume": <in the mesh file's units^3>}, ...]}``.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rarbot.buffer.atomic import atomic_write_bytes
from rarbot.weights.hashing import sha256_file

SCHEMA = "rarbot.collision_parts"
MANIFEST = "parts.json"
DEFAULT_THRESHOLD = 0.05  # CoACD's default concavity
MESH_SUFFIXES = (".obj", ".stl")
# Parts smaller than this fraction of the parts' total volume are dropped: slivers that MuJoCo
# may refuse as degenerate and that hold nothing.
MIN_PART_FRACTION = 1e-6


class DecomposeError(ValueError):
    """A spec or mesh that cannot be decomposed; the message names the file and the field."""


@dataclass(frozen=True)
class DecomposeResult:
    spec: Path
    mesh: Path
    parts_dir: Path
    volumes: list[float]  # per part, mesh units^3
    mesh_volume: float | None  # the mesh's own volume when it is closed, else None
    faces: int
    dropped: int  # slivers left out (MIN_PART_FRACTION)
    seconds: float
    change: str  # what was changed in the spec, "" when nothing

    def summary(self) -> str:
        total = sum(self.volumes)
        ratio = (
            f"; parts' volume {100 * total / self.mesh_volume:.0f}% of the mesh's"
            if self.mesh_volume
            else "; the mesh is not closed"
        )
        dropped = f", {self.dropped} sliver(s) left out" if self.dropped else ""
        return (
            f"{self.spec}: {self.mesh.name} ({self.faces} faces) -> {len(self.volumes)} convex "
            f"part(s) in {self.parts_dir.name}/ ({self.seconds:.1f} s{ratio}{dropped})"
        )


def _fail(spec: Path, field: str, message: str) -> DecomposeError:
    return DecomposeError(f"decompose: {spec}: field {field}: {message}")


def read_mesh_spec(spec_path: str | Path) -> tuple[dict[str, Any], Path]:
    """The spec (its keys in file order) and its mesh file, resolved against the spec file."""
    spec_path = Path(spec_path)
    try:
        spec = json.loads(spec_path.read_text())
    except OSError as exc:
        raise DecomposeError(f"decompose: {spec_path}: cannot read: {exc.strerror}") from exc
    except json.JSONDecodeError as exc:
        raise DecomposeError(f"decompose: {spec_path}: invalid JSON: {exc}") from exc
    if not isinstance(spec, dict):
        raise DecomposeError(f"decompose: {spec_path}: expected a JSON object at the top level")
    if "mesh" not in spec:
        if "mjcf" in spec:
            raise _fail(
                spec_path, "mesh", "expected a mesh spec (mjcf fragments give their own geoms)"
            )
        raise _fail(spec_path, "mesh", "missing (the .obj or .stl file to decompose)")
    if "mjcf" in spec:
        raise _fail(spec_path, "mesh", "give exactly one of mesh or mjcf")
    if not isinstance(spec["mesh"], str):
        raise _fail(spec_path, "mesh", f"expected a string, got {json.dumps(spec['mesh'])}")
    mesh = Path(os.path.normpath(spec_path.absolute().parent / spec["mesh"]))
    if mesh.suffix.lower() not in MESH_SUFFIXES:
        raise _fail(spec_path, "mesh", f"expected an .obj or .stl file, got {mesh}")
    if not mesh.is_file():
        raise _fail(spec_path, "mesh", f"file not found: {mesh}")
    return spec, mesh


def convex_parts(
    vertices: Any, faces: Any, threshold: float = DEFAULT_THRESHOLD, max_parts: int | None = None
) -> list[tuple[Any, Any]]:
    """CoACD's convex parts of a triangle mesh, as (vertices, faces) arrays."""
    import coacd
    import numpy as np

    coacd.set_log_level("error")
    mesh = coacd.Mesh(np.asarray(vertices, dtype=np.float64), np.asarray(faces, dtype=np.int32))
    parts = coacd.run_coacd(mesh, threshold=threshold, max_convex_hull=max_parts or -1)
    return [(np.asarray(v), np.asarray(f)) for v, f in parts]


def _check_parts_dir(spec: Path, parts_dir: Path) -> None:
    """An existing parts directory is replaced only if it holds nothing but what this writes."""
    if not parts_dir.exists():
        return
    if not parts_dir.is_dir():
        raise _fail(spec, "collision_parts", f"{parts_dir} exists and is not a directory")
    others = sorted(
        p.name
        for p in parts_dir.iterdir()
        if p.name != MANIFEST and not (p.name.startswith("part_") and p.suffix == ".obj")
    )
    if others:
        raise _fail(
            spec,
            "collision_parts",
            f"{parts_dir} holds files this tool did not write ({', '.join(others[:5])}); "
            "move them to decompose again",
        )


def _write_parts_dir(
    parts_dir: Path, parts: list[tuple[Any, Any]], volumes: list[float], manifest: dict
) -> None:
    """Writes the parts and their manifest into a new directory, then swaps it in."""
    import trimesh

    tmp = parts_dir.with_name(f".{parts_dir.name}.tmp-{os.getpid()}")
    old = parts_dir.with_name(f".{parts_dir.name}.old-{os.getpid()}")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    try:
        for i, (v, f) in enumerate(parts):
            text = trimesh.exchange.obj.export_obj(
                trimesh.Trimesh(v, f, process=False),
                include_normals=False,
                include_color=False,
                include_texture=False,
                header=None,
            )
            (tmp / f"part_{i:03d}.obj").write_text(text)
        manifest["parts"] = [
            {"file": f"part_{i:03d}.obj", "volume": vol} for i, vol in enumerate(volumes)
        ]
        (tmp / MANIFEST).write_text(json.dumps(manifest, indent=2) + "\n")
        if parts_dir.exists():
            parts_dir.rename(old)
        tmp.rename(parts_dir)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
        shutil.rmtree(old, ignore_errors=True)


def set_spec_field(spec_path: Path, spec: dict[str, Any], key: str, value: Any) -> str:
    """Sets spec[key] (in place when present, else last) and rewrites the file (indent 2);
    returns what changed ("" when nothing did)."""
    before = spec.get(key)
    if key in spec and before == value:
        return ""
    spec[key] = value
    atomic_write_bytes(spec_path, (json.dumps(spec, indent=2, ensure_ascii=False) + "\n").encode())
    was = "" if before is None else f" (was {json.dumps(before)})"
    return f'{spec_path}: set "{key}": {json.dumps(value)}{was}'


def check_options(threshold: float, max_parts: int | None) -> None:
    if not 0.01 <= threshold <= 1:
        raise DecomposeError(
            f"decompose: --threshold: expected a concavity in [0.01, 1], got {threshold}"
        )
    if max_parts is not None and max_parts < 1:
        raise DecomposeError(f"decompose: --max-parts: expected >= 1, got {max_parts}")


def decompose_spec(
    spec_path: str | Path, threshold: float = DEFAULT_THRESHOLD, max_parts: int | None = None
) -> DecomposeResult:
    """Decomposes the spec's mesh into convex parts, writes them into `<stem>.parts/` beside the
    spec and sets the spec's collision_parts to it."""
    import numpy as np
    import trimesh

    spec_path = Path(spec_path)
    check_options(threshold, max_parts)
    spec, mesh_path = read_mesh_spec(spec_path)
    parts_dir = spec_path.absolute().parent / f"{spec_path.stem}.parts"
    _check_parts_dir(spec_path, parts_dir)
    try:
        mesh = trimesh.load(mesh_path, force="mesh")
    except Exception as exc:  # trimesh raises what its parsers raise
        raise _fail(spec_path, "mesh", f"{mesh_path}: trimesh cannot read it: {exc}") from exc
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise _fail(spec_path, "mesh", f"{mesh_path}: no triangles")
    start = time.perf_counter()
    parts = convex_parts(mesh.vertices, mesh.faces, threshold, max_parts)
    seconds = time.perf_counter() - start
    volumes = [abs(float(trimesh.Trimesh(v, f, process=False).volume)) for v, f in parts]
    total = sum(volumes)
    keep = [i for i, vol in enumerate(volumes) if total > 0 and vol > MIN_PART_FRACTION * total]
    if not keep:
        raise _fail(spec_path, "mesh", f"{mesh_path}: CoACD gave no part with a volume")
    manifest = {
        "schema": SCHEMA,
        "source": mesh_path.name,
        "source_sha256": sha256_file(mesh_path),
        "threshold": threshold,
        "max_parts": max_parts,
    }
    _write_parts_dir(parts_dir, [parts[i] for i in keep], [volumes[i] for i in keep], manifest)
    change = set_spec_field(spec_path, spec, "collision_parts", parts_dir.name)
    return DecomposeResult(
        spec=spec_path,
        mesh=mesh_path,
        parts_dir=parts_dir,
        volumes=[volumes[i] for i in keep],
        mesh_volume=abs(float(mesh.volume)) if mesh.is_watertight else None,
        faces=int(np.asarray(mesh.faces).shape[0]),
        dropped=len(parts) - len(keep),
        seconds=seconds,
        change=change,
    )
