"""Simulator tools: `rarbot sim episode` (a scripted, recorded episode in the MuJoCo world).

Sub-commands are registered in SUBCOMMANDS (name -> module with add_arguments / main), so other
simulator tools (e.g. the catalog's) can add theirs with one line."""

from __future__ import annotations

import argparse
import importlib

# sub-command -> module providing add_arguments(parser) and main(args) -> int
SUBCOMMANDS: dict[str, str] = {
    "episode": "rarbot.sim.cli_episode",
    "catalog": "rarbot.sim.cli_catalog",
    "replay": "rarbot.sim.cli_replay",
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
