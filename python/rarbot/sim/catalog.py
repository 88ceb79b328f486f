"""The object catalog from Python: listing, look-up and a labelled contact sheet of every object
seen from the wrist camera at its bottleneck and from the third-person camera."""

from __future__ import annotations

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


def object_views(spec, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(wrist RGB at b^W, third-person RGB), uint8 HWC."""
    return _core.sim_object_views(spec, seed)


def contact_sheet(
    out: str | Path, config: ContactSheetConfig = ContactSheetConfig(), progress: bool = True
) -> Path:
    """Writes a PNG: for every catalog object its wrist view (left) and third-person view
    (right), titled name / class / task, grouped by split."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from tqdm import tqdm

    objects = catalog_objects(config.catalog_seed)
    cols = config.columns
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
        "rarbot catalog: wrist view at the bottleneck | third-person view   "
        "(green: train, blue: intra, red: inter)",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0, 1, 0.97), h_pad=0.6, w_pad=0.3)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out
