"""Thin entry: python training/train_align.py --buffer B --config training/configs/align_<name>.yaml --out models/<name>
(the same as `rarbot train-align ...`)."""

import argparse
import sys

from rarbot.align import cli

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=cli.__doc__)
    cli.add_arguments(parser)
    sys.exit(cli.main(parser.parse_args()))
