"""BC-GUAPO (paper Sec. IV-A): a coarse alignment network that sees only the live observation
(no retrieval, no goal image: the affordance is recognised implicitly) followed by a last-inch
BC policy from the bottleneck on.

`train_guapo` trains, from one memory buffer,
1. the aligner: rarbot.align.train.train_alignment with model.goal_conditioned false, on the
   same autonomous observations and labels (d^E to the bottleneck) as the method's aligner;
   exported to <out>/align/ (kind "alignment", goal_conditioned false);
2. the last-inch policy: rarbot.baselines.bc.train_bc on the demonstrations' trajectory frames
   (segment "trajectory": from b^W on, what the policy does after alignment); exported to
   <out>/policy/ (kind "policy", policy.method "bc-guapo");
both on the first `demos_per_object` demonstrations of each object (buffer order; 1 gives
BC-GUAPO-1, 10 BC-GUAPO-10), and writes <out>/guapo.json, the summary of the two.

Config (training/configs/guapo_*.yaml): `name`, `align` (an align config, as
training/configs/align_*.yaml; model.goal_conditioned is set false and may not be true) and
`policy` (a BC config, as training/configs/bc_*.yaml; segment "trajectory" or "auto", which
is taken as "trajectory")."""

from __future__ import annotations

import copy
import json
from dataclasses import dataclass
from pathlib import Path

import yaml

from rarbot.align.config import AlignConfig
from rarbot.baselines.bc import BCConfig, export_bc, first_per_object, require_frames, train_bc

SUMMARY_NAME = "guapo.json"
METHOD = "bc-guapo"


@dataclass
class GuapoConfig:
    name: str
    align: AlignConfig
    policy: BCConfig

    @staticmethod
    def from_dict(data: dict, source: str = "<GuapoConfig>") -> GuapoConfig:
        data = dict(data or {})
        unknown = sorted(set(data) - {"name", "align", "policy"})
        if unknown:
            raise ValueError(
                f"{source}: unknown keys {unknown}; expected some of ['align', 'name', 'policy']"
            )
        name = str(data.get("name", "guapo"))
        align = copy.deepcopy(data.get("align") or {})
        if not isinstance(align, dict):
            raise ValueError(f"{source}: align: expected a mapping (an align config)")
        model = align.setdefault("model", {}) or {}
        align["model"] = model
        if model.get("goal_conditioned", False) is not False:
            raise ValueError(
                f"{source}: align.model.goal_conditioned: expected false (BC-GUAPO's aligner "
                f"sees the live observation only), got {model['goal_conditioned']!r}"
            )
        model["goal_conditioned"] = False
        align.setdefault("name", f"{name}_align")
        try:
            align_cfg = AlignConfig.from_dict(align)
        except (TypeError, ValueError) as e:
            raise ValueError(f"{source}: align.{e}") from e
        policy = dict(data.get("policy") or {})
        policy.setdefault("name", f"{name}_policy")
        segment = policy.setdefault("segment", "trajectory")
        if segment not in ("trajectory", "auto"):
            raise ValueError(
                f"{source}: policy.segment: expected 'trajectory' (the last inch starts at the "
                f"bottleneck), got {segment!r}"
            )
        policy["segment"] = "trajectory"
        names = set(BCConfig.__dataclass_fields__)
        bad = sorted(set(policy) - names)
        if bad:
            raise ValueError(
                f"{source}: policy: unknown BC config fields {bad} (expected {sorted(names)})"
            )
        policy_cfg = BCConfig(**policy).validate(f"{source}: policy")
        if policy_cfg.image_size != align_cfg.image_size:
            raise ValueError(
                f"{source}: policy.image_size: expected the aligner's image_size "
                f"{align_cfg.image_size} (one camera), got {policy_cfg.image_size}"
            )
        return GuapoConfig(name, align_cfg, policy_cfg)

    @staticmethod
    def load(path: str | Path) -> GuapoConfig:
        path = Path(path)
        try:
            data = yaml.safe_load(path.read_text())
        except OSError as e:
            raise OSError(f"{path}: cannot read the BC-GUAPO config: {e}") from e
        return GuapoConfig.from_dict(data, str(path))


@dataclass
class GuapoResult:
    out_dir: Path
    align_manifest: Path | None
    policy_manifest: Path
    summary: dict


def train_guapo(
    buffer: str | Path,
    cfg: GuapoConfig,
    out_dir: str | Path,
    demos_per_object: int = 1,
    progress: bool = True,
) -> GuapoResult:
    """Trains and exports BC-GUAPO's aligner (<out>/align) and last-inch policy
    (<out>/policy); see the module's docstring."""
    from rarbot.align import dataset as D
    from rarbot.align.train import train_alignment
    from rarbot.buffer import MemoryBuffer

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    buf = MemoryBuffer.open(Path(buffer))
    chosen = first_per_object(buf.entries, demos_per_object)
    # the policy's frames are checked before the aligner's (longer) training
    require_frames(buf, [e for e in chosen if e.split == "train"])
    a = cfg.align
    splits = list(dict.fromkeys(a.data.train_splits + a.data.heldout_object_splits))
    demos = D.load_buffer_demos(
        buffer,
        splits,
        a.image_size,
        a.data.max_obs_per_demo,
        progress,
        names=[e.name for e in chosen],
    )
    aligned = train_alignment(demos, a, out / "align", progress=progress, export=True)
    net, info = train_bc(buf, cfg.policy, out / "policy", progress, demos_per_object, METHOD)
    policy_manifest = export_bc(net, cfg.policy, info, out / "policy")
    m = aligned.metrics
    summary = {
        "method": METHOD,
        "name": cfg.name,
        "buffer": str(buffer),
        "demos_per_object": int(demos_per_object),
        "align": {
            "dir": "align",
            "demos": [d.name for d in demos],
            "goal_conditioned": False,
            "backbone": a.model.backbone,
            "weights_random": m["weights_random"],
            "epochs_run": m["epochs_run"],
            "val_pose": m["val_pose"],
            "val_object": m["val_object"],
        },
        "policy": {
            "dir": "policy",
            "demos": info["demos"],
            "segment": info["segment"],
            "backbone": info["backbone"],
            "weights_random": info["weights_random"],
            "train_frames": info["train_frames"],
            "final_train_loss": info["final_train_loss"],
            "final_val_loss": info["final_val_loss"],
        },
    }
    (out / SUMMARY_NAME).write_text(json.dumps(summary, indent=2) + "\n")
    return GuapoResult(out, aligned.manifest, policy_manifest, summary)
