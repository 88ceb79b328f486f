"""`rarbot train-guapo --buffer BUFFER --out models/<name>
[--config training/configs/guapo_compact.yaml] [--demos-per-object N]`: trains BC-GUAPO's
non-goal-conditioned aligner and its last-inch BC policy (rarbot.baselines.guapo) and exports
<out>/align/ and <out>/policy/ for `rarbot-deploy --method bc-guapo --align-model <out>/align
--policy-model <out>/policy`."""

from __future__ import annotations

import argparse
import json
import sys

from rarbot.baselines.cli_train_bc import add_demos_per_object

DEFAULT_CONFIG = "training/configs/guapo_compact.yaml"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--buffer", required=True, help="memory buffer recorded with frames")
    parser.add_argument("--out", required=True, help="model directory (align/, policy/)")
    parser.add_argument("--config", default=DEFAULT_CONFIG, help="BC-GUAPO config YAML")
    add_demos_per_object(parser)
    parser.add_argument("--align-epochs", type=int, help="override align.train.epochs")
    parser.add_argument("--policy-steps", type=int, help="override policy.steps")
    parser.add_argument("--seed", type=int, help="override both seeds")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")


def main(args: argparse.Namespace) -> int:
    from rarbot.align.dataset import AlignDataError
    from rarbot.baselines.guapo import GuapoConfig, train_guapo
    from rarbot.buffer import BufferError

    try:
        cfg = GuapoConfig.load(args.config)
        if args.align_epochs is not None:
            cfg.align.train.epochs = args.align_epochs
        if args.policy_steps is not None:
            cfg.policy.steps = args.policy_steps
        if args.seed is not None:
            cfg.align.train.seed = cfg.policy.seed = args.seed
        cfg.align.validate()
        cfg.policy.validate(args.config)
        res = train_guapo(args.buffer, cfg, args.out, args.demos_per_object, not args.quiet)
    except (BufferError, AlignDataError, ValueError, OSError) as exc:
        print(f"rarbot train-guapo: {exc}", file=sys.stderr)
        return 2
    s = res.summary
    print(json.dumps({k: s[k] for k in ("demos_per_object", "align", "policy")}, indent=2))
    print(f"policy frames: segment {s['policy']['segment']!r}")
    print(f"exported {res.align_manifest} and {res.policy_manifest}")
    return 0
