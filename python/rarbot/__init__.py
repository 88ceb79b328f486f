"""rarbot: one-shot robot manipulation by retrieval, alignment and replay.

The C++ core lives in the private extension ``rarbot._core``; its public names are
re-exported here. Pure-Python subpackages: ``rarbot.buffer``, ``rarbot.sim``,
``rarbot.align``, ``rarbot.retrieval``, ``rarbot.runtime``, ``rarbot.weights``.
"""

from __future__ import annotations

__version__ = "0.1.0"

try:
    from rarbot import _core  # noqa: F401
    from rarbot._core import *  # noqa: F401,F403
except ImportError as exc:  # pragma: no cover - only when the extension was not built
    _core = None
    _core_import_error = exc
