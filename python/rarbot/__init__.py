"""rarbot: one-shot robot manipulation by retrieval, alignment and replay.

The C++ core lives in the private extension ``rarbot._core``; its public names are
re-exported here. Pure-Python subpackages: ``rarbot.buffer``, ``rarbot.sim``,
``rarbot.align``, ``rarbot.retrieval``, ``rarbot.runtime``, ``rarbot.weights``.
"""

from __future__ import annotations

__version__ = "0.1.0"


def _preload_triton() -> None:
    # The renderer's GL driver (Mesa llvmpipe, behind EGL or OSMesa) loads libLLVM into the
    # process with global symbols; triton's libtriton.so, which torch imports lazily (importing
    # torchvision, torch.compile), carries its own static LLVM whose initialisers then bind to
    # the first one and crash (segfault in llvm::DebugCounter while dlopen-ing libtriton).
    # Loading triton first, while no GL driver is in the process, avoids the clash (0.3 s).
    import importlib.util

    if importlib.util.find_spec("triton") is not None:
        try:
            import triton  # noqa: F401
        except Exception:  # a broken triton only matters to torch.compile users
            pass


_preload_triton()

try:
    from rarbot import _core  # noqa: F401
    from rarbot._core import *  # noqa: F401,F403
except ImportError as exc:  # pragma: no cover - only when the extension was not built
    _core = None
    _core_import_error = exc
