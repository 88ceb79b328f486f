"""rarbot.robots.franka: a Franka FR3 through franky (libfranka), and its simulated scene.

- ``FrankaDriver`` / ``FrankaSimDriver`` (driver.py): the arm as a ``rarbot._core.Robot``,
  served by ``rarbot robot serve --driver franka --robot-ip HOST --camera sim|realsense``.
- cameras.py: ``RealSenseCamera`` and ``SimWristCamera`` behind one ``Camera`` interface.
- ``rarbot robot franka-sim --object NAME`` (cli.py, scene_spec.py, scene_server.py): franky-sim's
  MuJoCo FR3 with rarbot's table, one object and a wrist RGB-D camera, in its own process
  (franky-sim's MuJoCo and rarbot._core's must never share one).

docs/franka.md has the real-robot and the simulated steps. Imports are lazy: franky is loaded
when a driver connects, never at ``import rarbot.robots.franka``."""

from __future__ import annotations

from typing import Any

__all__ = [
    "FrankaConfig",
    "FrankaDriver",
    "FrankaError",
    "FrankaSimDriver",
    "RealSenseCamera",
    "RealSenseConfig",
    "SimWristCamera",
    "make_franka_driver",
]

_WHERE = {
    "FrankaConfig": "driver",
    "FrankaDriver": "driver",
    "FrankaError": "driver",
    "FrankaSimDriver": "driver",
    "make_franka_driver": "driver",
    "RealSenseCamera": "cameras",
    "RealSenseConfig": "cameras",
    "SimWristCamera": "cameras",
}


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        import importlib

        return getattr(importlib.import_module(f"rarbot.robots.franka.{_WHERE[name]}"), name)
    raise AttributeError(f"module 'rarbot.robots.franka' has no attribute {name!r}")
