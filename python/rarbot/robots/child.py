"""`rarbot robot serve` in a child process on a free loopback port, for scripts that drive a
served arm end to end (rarbot demo --memory-from taught, the teaching benchmark)."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def served_in_child(*serve_args: str, start_timeout_s: float = 60.0) -> Iterator[str]:
    """Yields the HOST:PORT the child listens on; SIGTERM (then SIGKILL) on leaving."""
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "rarbot.cli",
            "robot",
            "serve",
            *serve_args,
            "--address",
            "127.0.0.1:0",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    try:
        address = None
        deadline = time.monotonic() + start_timeout_s
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            if "listening on " in line:
                address = line.split("listening on ", 1)[1].split()[0]
                break
        if address is None:
            raise RuntimeError(f"rarbot robot serve {' '.join(serve_args)} did not start")
        yield address
    finally:
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
