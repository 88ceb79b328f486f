"""A process that renders first and imports torchvision (hence triton) afterwards must not
crash: the GL driver's libLLVM and triton's static LLVM clash unless triton loads first, which
`import rarbot` arranges (rarbot/__init__.py). Run in a child process: a crash is a segfault."""

import subprocess
import sys

SCRIPT = """
import rarbot._core as C
world = C.World("can_train_0")
renderer = C.Renderer(world)
rgb, depth = renderer.render_wrist(world)
import torchvision  # imports triton through torch
print("ok", int(rgb.mean() > 0))
"""


def test_render_then_import_torchvision_does_not_crash():
    r = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, f"exit {r.returncode}: {r.stderr[-2000:]}"
    assert r.stdout.strip() == "ok 1"
