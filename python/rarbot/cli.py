"""The ``rarbot`` command line. Every verb is a thin ``main(args)`` over a library function,
registered here by module path so that subpackages stay independent."""

from __future__ import annotations

import argparse
import importlib
import sys

# verb -> module providing add_arguments(parser) and main(args) -> int
VERBS: dict[str, str] = {
    "train-align": "rarbot.align.cli",
    "train-bc": "rarbot.baselines.cli_train_bc",
    "train-guapo": "rarbot.baselines.cli_train_guapo",
    "export-align": "rarbot.align.export_cli",
    "eval-align": "rarbot.align.evaluate_cli",
    "weights": "rarbot.weights.cli",
    "extract-features": "rarbot.retrieval.cli.extract_features",
    "eval-retrieval": "rarbot.retrieval.cli.eval_retrieval",
    "export-encoder": "rarbot.retrieval.cli.export_encoder",
    "train-encoder": "rarbot.retrieval.cli.train_encoder",
    "demo": "rarbot.demo",
    "sim": "rarbot.sim.cli",
    "teach": "rarbot.teach.cli_teach",
    "collect": "rarbot.teach.cli_collect",
    "replay": "rarbot.teach.cli_replay",
    "deploy": "rarbot.runtime.cli_deploy",
    "eval": "rarbot.eval.cli",
    "experiment": "rarbot.experiments.cli",
    "buffer-info": "rarbot.buffer.cli",
    "robot": "rarbot.robots.cli",
}


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser; with `only`, imports just that verb's module (a fast start, and one broken
    optional module cannot take the whole CLI down)."""
    parser = argparse.ArgumentParser(prog="rarbot", description=__doc__)
    sub = parser.add_subparsers(dest="verb", required=True, metavar="VERB")
    for verb, module_name in VERBS.items():
        if only is not None and verb != only:
            sub.add_parser(verb)
            continue
        module = importlib.import_module(module_name)
        doc = (module.__doc__ or "").strip().splitlines()
        p = sub.add_parser(
            verb,
            help=doc[0] if doc else None,
            description=module.__doc__,
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        module.add_arguments(p)
        p.set_defaults(_module=module)
    return parser


def main(argv: list[str] | None = None) -> int:
    import rarbot

    if rarbot._core is None:  # every verb needs the C++ extension: say why it did not load
        raise SystemExit(
            f"rarbot: the C++ extension rarbot._core did not load: {rarbot._core_import_error} "
            "(in a checkout: make install; from a wheel: the Debian packages of "
            "scripts/setup_system.sh and the torch it was built against, docs/development.md)"
        )
    argv = list(sys.argv[1:] if argv is None else argv)
    only = argv[0] if argv and argv[0] in VERBS else None
    args = build_parser(only).parse_args(argv)
    return int(args._module.main(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
