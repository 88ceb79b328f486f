"""rarbot.sim: the MuJoCo tabletop world behind the robot interface.

``World`` (scene, physics, state queries), ``Renderer`` (headless EGL / OSMesa RGB-D),
``SimRobot`` (a ``rarbot._core.Robot``), ``VideoRecorder``, all implemented in C++
(``rarbot._core``). ``make_robot`` builds the three in one call::

    from rarbot.sim import make_robot
    robot = make_robot("mug_train_0", seed=3)
    rgb, depth = robot.observe_arrays()      # uint8 (128, 128, 3), float32 metres
    robot.move_to(rarbot.Pose4(0.0, 0.0, 0.4, 0.0))

Threading: a Renderer's OpenGL context belongs to the thread that created it.
"""

from __future__ import annotations

from rarbot.sim.world import (  # noqa: F401
    ObjectLike,
    SimSetup,
    bottleneck_world_pose,
    make_robot,
    make_world,
    object_spec,
)

try:
    from rarbot._core import (  # noqa: F401
        Catalog,
        GlBackend,
        GripperConfig,
        ObjectPlacement,
        ObjectSpec,
        Renderer,
        SimRobot,
        SimRobotConfig,
        VideoRecorder,
        World,
        WorldConfig,
    )
except ImportError:  # pragma: no cover - the extension was built without the simulator
    pass
