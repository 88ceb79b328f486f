"""Simulator tools: `rarbot sim episode` (a scripted, recorded episode in the MuJoCo world),
`rarbot sim catalog` (the object catalog or its contact sheet), `rarbot sim replay` (the
open-loop replay table) and `rarbot sim decompose` (convex collision parts of a user mesh).

Each sub-command is a module named in SUBCOMMANDS with add_arguments(parser) and main(args); its
docstring's first line is the sub-command's help, so a new tool is one line here."""

from __future__ import annotations

import argparse
import importlib

# sub-command -> module providing add_arguments(parser) and main(args) -> int
SUBCOMMANDS: dict[str, str] = {
    "episode": "rarbot.sim.cli_episode",
    "catalog": "rarbot.sim.cli_catalog",
    "replay": "rarbot.sim.cli_replay",
    "decompose": "rarbot.sim.cli_decompose",
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="sim_command", required=True, metavar="COMMAND")
    for name, module_name in SUBCOMMANDS.items():
        module = importlib.import_module(module_name)
        doc = (module.__doc__ or "").strip().splitlines()
        p = sub.add_parser(name, help=doc[0] if doc else None, description=module.__doc__)
        module.add_arguments(p)
        p.set_defaults(_sim_module=module)


def main(args: argparse.Namespace) -> int:
    return int(args._sim_module.main(args) or 0)
