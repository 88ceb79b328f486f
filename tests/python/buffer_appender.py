"""Child process of test_buffer_kill.py: appends large demonstrations forever until killed.

usage: python buffer_appender.py <buffer dir> <first seed> python|cpp
Prints "ready" once imports are done, then each committed name.
"""

from __future__ import annotations

import sys

from rarbot.buffer import MemoryBuffer
from rarbot.testing.random_demos import random_demonstration

SIZE = {"height": 64, "width": 64, "num_observations": 24}


def demo(seed: int):
    return random_demonstration(seed, object_id=f"obj_{seed}", **SIZE)


def main() -> None:
    path, seed, kind = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    if kind == "cpp":
        from rarbot import _core

        buffer = _core.MemoryBuffer.open(path, skip_invalid=True)
    else:
        buffer = MemoryBuffer.open(path, skip_invalid=True)
    print("ready", flush=True)
    while True:
        print(buffer.append(demo(seed)), flush=True)
        seed += 1


if __name__ == "__main__":
    main()
