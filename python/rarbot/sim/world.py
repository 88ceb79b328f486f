"""Building simulated worlds and robots from a catalog name or an ObjectSpec."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Union

from rarbot import constants

ObjectLike = Union[
    str, "object", None
]  # catalog name, rarbot._core.ObjectSpec, or None (empty scene)


def _core():
    from rarbot import _core

    if _core is None or not hasattr(_core, "World"):
        raise ImportError(
            "rarbot._core was built without the simulator (RARBOT_WITH_SIM=OFF or MuJoCo missing); "
            "install libmujoco-dev and rebuild with `make install`"
        )
    return _core


def _cpp_default(read):
    """A field whose default is read from default-constructed C++ structs (one source)."""
    return field(default_factory=lambda: read(_core()))


@dataclass
class SimSetup:
    """Settings of a simulated robot: a few of WorldConfig / SimRobotConfig, with their C++
    defaults."""

    image_size: int = _cpp_default(lambda core: core.WorldConfig().wrist_camera.height)
    fovy_deg: float = _cpp_default(lambda core: core.WorldConfig().wrist_camera.fovy_deg)
    backend: str = ""  # "" = $RARBOT_GL or egl
    shadows: bool = _cpp_default(lambda core: core.WorldConfig().shadows)
    offsamples: int = _cpp_default(lambda core: core.WorldConfig().offsamples)
    # metres, half range around the table centre (WorldConfig's x and y ranges)
    object_xy_range: float = _cpp_default(lambda core: core.WorldConfig().object_x_range)
    object_yaw_range: float = _cpp_default(lambda core: core.WorldConfig().object_yaw_range)
    max_linear_speed: float = _cpp_default(lambda core: core.SimRobotConfig().max_linear_speed)
    catalog_seed: int = 0
    extra: dict = field(default_factory=dict)  # other WorldConfig attributes by name

    def __post_init__(self) -> None:
        if self.backend and self.backend not in constants.SIM_GL_BACKENDS:
            raise ValueError(
                f"SimSetup.backend: expected one of {constants.SIM_GL_BACKENDS} or '', got {self.backend!r}"
            )
        if self.image_size <= 0:
            raise ValueError(f"SimSetup.image_size: expected > 0, got {self.image_size}")

    def world_config(self):
        core = _core()
        config = core.WorldConfig()
        config.wrist_camera = core.CameraIntrinsics(self.image_size, self.image_size, self.fovy_deg)
        config.shadows = self.shadows
        config.offsamples = self.offsamples
        config.object_x_range = self.object_xy_range
        config.object_y_range = self.object_xy_range
        config.object_yaw_range = self.object_yaw_range
        for key, value in self.extra.items():
            if not hasattr(config, key):
                raise ValueError(f"SimSetup.extra: WorldConfig has no attribute {key!r}")
            setattr(config, key, value)
        return config


def object_spec(obj: ObjectLike, catalog_seed: int = 0):
    """An ObjectSpec from a catalog name (or a path to a user JSON spec), or the spec itself."""
    core = _core()
    if obj is None or isinstance(obj, core.ObjectSpec):
        return obj
    if isinstance(obj, (str, os.PathLike)):
        from rarbot.sim.catalog import resolve_objects

        specs = resolve_objects([os.fspath(obj)], catalog_seed)
        if len(specs) != 1:
            raise ValueError(
                f"object {os.fspath(obj)!r} selects {len(specs)} objects; expected one"
            )
        return specs[0]
    raise TypeError(
        f"expected a catalog object name, a spec path or an ObjectSpec, got {type(obj).__name__}"
    )


def make_world(obj: ObjectLike = None, seed: int | None = 0, setup: SimSetup | None = None):
    """A World with `obj`, reset with `seed` (None: not reset)."""
    setup = setup or SimSetup()
    core = _core()
    world = core.World(object_spec(obj, setup.catalog_seed), setup.world_config())
    if seed is not None:
        world.reset(seed)
    return world


def make_robot(obj: ObjectLike = None, seed: int | None = 0, setup: SimSetup | None = None):
    """A SimRobot (world + renderer) with `obj`, reset with `seed`."""
    setup = setup or SimSetup()
    core = _core()
    world = make_world(obj, seed, setup)
    renderer = core.Renderer(world, setup.backend)
    config = core.SimRobotConfig()
    config.max_linear_speed = setup.max_linear_speed
    return core.SimRobot(world, renderer, config)


def bottleneck_world_pose(world):
    """b^W: the object's bottleneck pose b^O (object frame) applied to the object's 4-DoF pose."""
    core = _core()
    return core.apply_displacement(world.object_pose(), world.object.bottleneck_in_object)
