"""Pictures of closed-loop alignment results (`rarbot eval-align --out`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rarbot import _core

# The runtime's alignment defaults (servo_loop.h), read from the C++ struct.
_ALIGN = _core.AlignConfig()


def plot_closed_loop(result: dict, path: str | Path) -> None:
    """Three panels per split: the CDF of the final translation and rotation errors (to the
    nearest equivalent bottleneck), with the 5 mm / 2 degree bar marked, and the iterations.
    With the registration refinement (result["refine"]), dashed in the same colour: the same
    trials where the network had stopped."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    trials = result.get("trials", [])
    splits = list(dict.fromkeys(t["split"] for t in trials))
    fig, ax = plt.subplots(1, 3, figsize=(13, 3.6))
    for split in splits:
        rows = [t for t in trials if t["split"] == split]
        rate = np.mean([t["success"] for t in rows])
        label = f"{split} ({len(rows)} trials, {100 * rate:.0f}% within 5 mm & 2°)"
        refined = bool(result.get("refine")) and all("network_trans_mm" in t for t in rows)
        if refined:
            net = np.mean([t["network_trans_mm"] < 5 and t["network_rot_deg"] < 2 for t in rows])
            label = f"{split} + registration ({len(rows)} trials, {100 * rate:.0f}% within bar)"
        for a, key in ((ax[0], "trans_mm"), (ax[1], "rot_deg")):
            v = np.sort([max(t[key], 1e-2) for t in rows])
            (line,) = a.step(v, np.arange(1, len(v) + 1) / len(v), where="post", label=label)
            if refined:
                w = np.sort([max(t[f"network_{key}"], 1e-2) for t in rows])
                a.step(
                    w,
                    np.arange(1, len(w) + 1) / len(w),
                    where="post",
                    ls="--",
                    color=line.get_color(),
                    label=f"{split}, network alone ({100 * net:.0f}%)",
                )
        ax[2].hist(
            [t["iterations"] for t in rows], bins=np.arange(0.5, 32.5, 1), alpha=0.5, label=split
        )
    ax[0].axvline(_ALIGN.stop_translation_m * 1000, color="k", ls="--", lw=0.8)
    ax[1].axvline(np.degrees(_ALIGN.stop_rotation_rad), color="k", ls="--", lw=0.8)
    ax[0].set(xscale="log", xlabel="final translation error (mm)", ylabel="fraction of trials")
    ax[1].set(xscale="log", xlabel="final rotation error (deg)")
    ax[2].set(xlabel="iterations (30 = limit)", ylabel="trials")
    ax[0].legend(fontsize=7, loc="upper left")
    ax[2].legend(fontsize=7)
    name = result.get("model") or "model"
    fig.suptitle(f"closed-loop alignment: {name} ({result.get('backbone')})")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
