"""The ``rarbot`` command line. Every verb is a thin ``main(args)`` over a library function,
registered here by module path so that subpackages stay independent."""

from __future__ import annotations

import argparse
import importlib
import sys

# verb -> module providing add_arguments(parser) and main(args) -> int
VERBS: dict[str, str] = {
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="rarbot", description=__doc__)
    sub = parser.add_subparsers(dest="verb", required=True)
    for verb, module_name in VERBS.items():
        module = importlib.import_module(module_name)
        p = sub.add_parser(verb, help=(module.__doc__ or "").strip().splitlines()[0] if module.__doc__ else None)
        module.add_arguments(p)
        p.set_defaults(_module=module)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args._module.main(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
