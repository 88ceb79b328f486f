"""Stages of a multi-verb job (`rarbot demo`, `rarbot experiment`): each stage is one `rarbot`
verb run as its own process, skipped when its output exists, so a job interrupted at any point
resumes where it stopped and every stage can be rerun alone from the command it prints."""

from __future__ import annotations

import shlex
import subprocess
import sys
import time
from pathlib import Path

RARBOT = [sys.executable, "-m", "rarbot.cli"]


class StageFailed(SystemExit):
    """A stage's process exited with an error; the message holds the command to rerun."""


def run_stage(
    tag: str, stage: str, argv: list[str], done_marker: Path, force: bool = False, ok_codes=(0,)
) -> bool:
    """Runs `argv` unless `done_marker` exists (or `force`); returns whether it ran. Raises
    StageFailed naming the stage and the exit code otherwise."""
    if done_marker.exists() and not force:
        print(f"[{tag}] {stage}: already done ({done_marker}); --force redoes it", flush=True)
        return False
    print(f"\n[{tag}] {stage}: {shlex.join(argv)}", flush=True)
    t0 = time.monotonic()
    rc = subprocess.run(argv).returncode
    if rc not in ok_codes:
        raise StageFailed(f"[{tag}] {stage} failed (exit {rc}); rerun the command above to see why")
    print(f"[{tag}] {stage}: done in {time.monotonic() - t0:.0f} s", flush=True)
    return True
