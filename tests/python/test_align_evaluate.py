"""Closed-loop alignment (Algorithm 2) on the synthetic environment."""

import numpy as np
import pytest

# Loaded at collection, before any test makes a renderer: importing torchvision (which pulls in
# triton through torch._dynamo) AFTER an EGL renderer exists segfaults inside the native libraries
# (repro: make_robot(...) then `import torchvision`), and test_align_model needs torchvision.
import torchvision  # noqa: F401

from rarbot.align.evaluate import (
    SyntheticAlignEnv,
    align_closed_loop,
    apply_displacement,
    displacement_in_ee,
    summarise,
)


def test_displacement_round_trip():
    rng = np.random.default_rng(0)
    for _ in range(20):
        p = np.r_[rng.normal(size=3), rng.uniform(-np.pi, np.pi)]
        b = np.r_[rng.normal(size=3), rng.uniform(-np.pi, np.pi)]
        np.testing.assert_allclose(apply_displacement(p, displacement_in_ee(p, b)), b, atol=1e-12)


def test_closed_loop_converges_with_a_noisy_oracle_and_fails_with_a_bad_one():
    b = np.array([0.5, 0.0, 0.1, 0.2])
    rng = np.random.default_rng(1)

    def oracle(env, scale):
        return lambda rgb, depth, grgb, gdepth: (
            scale * displacement_in_ee(env.p, b) + rng.normal(0, 1e-4, 4)
        )

    results = []
    for k in range(5):
        env = SyntheticAlignEnv(b, b + np.r_[rng.uniform(-0.03, 0.03, 3), 0.3], size=32, seed=k)
        goal = env._render(np.zeros(4), 32, 0)
        results.append(align_closed_loop(oracle(env, 0.7), env, goal[0], goal[1], b))
    s = summarise(results)
    assert s["success_rate"] == 1.0 and 2 <= s["iterations_mean"] <= 10
    env = SyntheticAlignEnv(b, b + np.r_[0.03, 0, 0, 0], size=32)
    bad = align_closed_loop(lambda *a: np.zeros(4), env, goal[0], goal[1], b, max_iterations=3)
    assert not bad.success and bad.iterations == 1 and bad.trans_mm == pytest.approx(30.0)
    with pytest.raises(ValueError, match="non-finite"):
        align_closed_loop(lambda *a: np.full(4, np.nan), env, goal[0], goal[1], b)


def test_an_unobservable_rotation_stops_after_the_settle_iterations():
    """A can's yaw cannot be seen: a network that predicts a constant 2.5 degrees would block
    the 2 degree stop forever; like the C++ loop, the eval stops after `settle` iterations in a
    row within 5 mm."""
    b = np.array([0.5, 0.0, 0.1, 0.2])

    def can(env):
        return lambda *a: np.r_[displacement_in_ee(env.p, b)[:3], np.radians(2.5)]

    env = SyntheticAlignEnv(b, b + np.r_[0.02, -0.01, 0.01, 0.0], size=16)
    goal = env._render(np.zeros(4), 16, 0)
    strict = align_closed_loop(can(env), env, goal[0], goal[1], b, settle=0)
    assert strict.iterations == 30
    env = SyntheticAlignEnv(b, b + np.r_[0.02, -0.01, 0.01, 0.0], size=16)
    settled = align_closed_loop(can(env), env, goal[0], goal[1], b)
    assert settled.iterations < 30 and settled.trans_mm < 5


@pytest.mark.slow
def test_sim_adapter_converges_with_an_oracle():
    """SimAlignEnv drives the real SimRobot: an oracle predictor (80% of the true d^E) reaches
    b^W within 5 mm / 2 degrees from the 70 cm start."""
    from rarbot import _core

    if _core is None or not hasattr(_core, "World"):
        pytest.skip("rarbot._core built without the simulator")
    from rarbot.align.evaluate import SimAlignEnv
    from rarbot.sim.world import bottleneck_world_pose, make_robot

    robot = make_robot("mug_train_0", 1000)  # a catalog or MuJoCo regression fails here
    b = np.asarray(bottleneck_world_pose(robot.world).to_numpy())
    env = SimAlignEnv(robot)
    rgb, depth = env.observe()
    assert np.linalg.norm(displacement_in_ee(env.pose(), b)[:3]) > 0.2
    res = align_closed_loop(lambda *a: 0.8 * displacement_in_ee(env.pose(), b), env, rgb, depth, b)
    assert res.success and res.iterations >= 2 and not env.failures


@pytest.mark.slow
def test_registration_refinement_corrects_an_under_turning_network_in_sim():
    """The trained networks read a small turn near the bottleneck at about half its size, so
    the loop stops 2-5 degrees off. With refine, the runtime's own registration
    (rarbot._core.register_to_goal) takes the arm the rest of the way; the trial keeps the
    network's error where it had stopped."""
    from rarbot import _core

    if _core is None or not hasattr(_core, "World"):
        pytest.skip("rarbot._core built without the simulator")
    from rarbot.align.evaluate import SimAlignEnv
    from rarbot.sim.world import bottleneck_world_pose, make_robot

    results = {}
    for refine in (False, True):
        robot = make_robot("toaster_train_0", 1000)
        b = np.asarray(bottleneck_world_pose(robot.world).to_numpy())
        env = SimAlignEnv(robot)
        start = env.pose()
        env.move_to(b)
        goal_rgb, goal_depth = env.observe()
        env.move_to(apply_displacement(b, np.r_[0.02, -0.01, 0.02, np.radians(15)]))

        def under_turning(*_, env=env, b=b):
            d = displacement_in_ee(env.pose(), b)
            return np.r_[d[:3], 0.4 * d[3]]

        config = _core.RegistrationConfig()
        config.enabled = refine
        results[refine] = align_closed_loop(
            under_turning, env, goal_rgb, goal_depth, b, symmetry=2, axis=b[:2], refine=config
        )
        assert not env.failures and np.linalg.norm(start[:3] - b[:3]) > 0.2
    plain, refined = results[False], results[True]
    assert not plain.success and plain.rot_deg > 2 and plain.refine_steps == 0
    assert refined.network_rot_deg == pytest.approx(plain.rot_deg, abs=0.5)
    assert refined.success and refined.rot_deg < 0.5 and refined.trans_mm < 2
    assert refined.refine_steps >= 1 and refined.refinement.startswith("converged")
