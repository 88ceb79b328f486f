"""The object catalog from Python: listing, look-up and a labelled contact sheet of every object
seen from the wrist camera at its bottleneck and from the third-person camera."""

from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rarbot import _core


@dataclass(frozen=True)
class ContactSheetConfig:
    catalog_seed: int = 0
    placement_seed: int = 0
    columns: int = 9
    dpi: int = 110


def catalog_objects(catalog_seed: int = 0, split: str | None = None) -> list:
    """ObjectSpecs of the procedural catalog (optionally one split)."""
    catalog = _core.Catalog.procedural(catalog_seed)
    return list(catalog.split(split) if split else catalog.objects())


ObjectItems = str | os.PathLike | Iterable[str | os.PathLike]


def _items(items: ObjectItems) -> list[str]:
    if isinstance(items, (str, os.PathLike)):
        items = [items]
    out: list[str] = []
    for item in items:
        # rarbot-deploy's --objects is comma-separated: accept that form here too
        out.extend(part for part in os.fspath(item).split(",") if part)
    return out


def resolve_objects(items: ObjectItems, catalog_seed: int = 0) -> list:
    """ObjectSpecs of catalog names, 'split:NAME' / 'split:all', user spec .json files and
    directories of specs (every *.json in it, sorted), mixed, in order: the one resolver of every
    command's --objects (rarbot-deploy calls the same C++ sim::ResolveObjects). ValueError for an
    unknown name, a missing path or two objects of one name; RuntimeError naming the file and
    the field for a wrong spec."""
    return list(_core.resolve_objects(_items(items), catalog_seed))


def expand_object_items(items: ObjectItems) -> list[str]:
    """`items` with each directory replaced by its spec files (sorted, as resolve_objects reads
    them): one item per object where a caller keeps items (rarbot experiment shards by object
    and hands each item to collect / eval)."""
    out: list[str] = []
    for item in _items(items):
        if os.path.isdir(item):
            out.extend(str(p) for p in sorted(Path(item).glob("*.json")) if p.is_file())
        else:
            out.append(item)
    return out


def object_views(spec, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(wrist RGB at b^W, third-person RGB), uint8 HWC."""
    return _core.sim_object_views(spec, seed)


def contact_sheet(
    out: str | Path,
    config: ContactSheetConfig = ContactSheetConfig(),
    progress: bool = True,
    objects: list | None = None,
) -> Path:
    """Writes a PNG: for every catalog object (or every ObjectSpec of `objects`, e.g. a user's
    resolve_objects(dir)) its wrist view at the bottleneck (left) and third-person view (right),
    titled name / class / task, framed by split."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from tqdm import tqdm

    objects = list(objects) if objects is not None else catalog_objects(config.catalog_seed)
    cols = min(config.columns, max(1, len(objects)))
    rows = (len(objects) + cols - 1) // cols
    fig = plt.figure(figsize=(cols * 2.6, rows * 1.55), dpi=config.dpi)
    split_colour = {"train": "#1b7837", "intra": "#2166ac", "inter": "#b2182b"}
    for i, spec in enumerate(tqdm(objects, desc="rendering catalog", disable=not progress)):
        wrist, third = object_views(spec, config.placement_seed)
        # Crop the third-person view around the table centre and match the wrist view's height.
        h, w = third.shape[:2]
        crop = third[h // 6 : h - h // 6, w // 6 : w - w // 6]
        step = max(1, crop.shape[0] // wrist.shape[0])
        crop = crop[::step, ::step][: wrist.shape[0]]
        if crop.shape[0] < wrist.shape[0]:
            crop = np.pad(crop, ((0, wrist.shape[0] - crop.shape[0]), (0, 0), (0, 0)))
        tile = np.concatenate([wrist, np.full((wrist.shape[0], 3, 3), 255, np.uint8), crop], axis=1)
        ax = fig.add_subplot(rows, cols, i + 1)
        ax.imshow(tile)
        ax.set_xticks([])
        ax.set_yticks([])
        colour = split_colour.get(spec.split, "black")
        for s in ax.spines.values():
            s.set_edgecolor(colour)
            s.set_linewidth(2.5)
        ax.set_title(
            f"{spec.name}\n{spec.object_class} · {spec.task}", fontsize=7, color=colour, pad=2
        )
    fig.suptitle(
        "wrist view at the bottleneck | third-person view   (green: train, blue: intra, red: inter)",
        fontsize=10 if cols > 3 else 7,
    )
    fig.tight_layout(rect=(0, 0, 1, 0.97), h_pad=0.6, w_pad=0.3)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out
