"""The simulated arm as a driver to serve: a ``_core.SimRobot`` built as
``rarbot.sim.make_robot`` builds it, its episode started from a seed (so ``SimControl``'s
``TaskOutcome`` judges the task from the first call on)."""

from __future__ import annotations

from typing import Any

from rarbot.sim.world import ObjectLike, SimSetup, make_robot


def make_sim_driver(
    object_name_or_spec: ObjectLike,
    catalog_seed: int = 0,
    seed: int = 0,
    backend: str | None = None,
    max_linear_speed: float | None = None,
) -> Any:
    """A SimRobot with the catalog object (a name, a user spec path or an ObjectSpec), the
    scene placed from `seed`. backend: "egl", "osmesa" or None ($RARBOT_GL or egl);
    max_linear_speed: m/s (None: SimSetup's default)."""
    setup = SimSetup(catalog_seed=catalog_seed, backend=backend or "")
    if max_linear_speed is not None:
        setup.max_linear_speed = max_linear_speed
    robot = make_robot(object_name_or_spec, seed=None, setup=setup)
    robot.reset_episode(seed)  # World.reset(seed) plus the task monitor of this episode
    return robot
