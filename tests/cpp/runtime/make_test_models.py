"""Writes two tiny TorchScript models with manifests for the runtime's tests (real LibTorch
loads them): an alignment model computing d^E analytically from the poses the test robot
encodes in depth[0, 0:4] (+10 offset), and an encoder giving the one-hot of the object id in
depth[0, 4]. Also the baselines' stand-ins: align_nogoal (not goal-conditioned: the analytic d^E
to the fixed pose NOGOAL_TARGET, whatever the goal), align_still (not goal-conditioned, predicts
zero: aligned at once, on any image) and policy_bc / policy_guapo (kind "policy", methods "bc"
and "bc-guapo": a constant slow descent with the gripper open, at 20 Hz). Usage: make_test_models.py OUT_DIR SIZE NUM_OBJECTS (the manifests are written by
rarbot.testing.standin_models.write_model, imported from this checkout)."""

import sys
from pathlib import Path

import torch

# Runs stand-alone (ctest, pytest: `python make_test_models.py ...`), installed package or not.
sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "python"))
from rarbot.testing.standin_models import (  # noqa: E402
    alignment_io,
    encoder_io,
    policy_io,
    write_model,
)

# align_nogoal's bottleneck: demo 1 of tests/cpp/runtime/test_robot.h MakeMemory
NOGOAL_TARGET = (0.41, -0.05, 0.2, -0.3)
POLICY_TWIST_VZ = 0.01  # m/s, down (z_E points down)


class Align(torch.nn.Module):
    def forward(
        self,
        rgb_live: torch.Tensor,
        depth_live: torch.Tensor,
        rgb_goal: torch.Tensor,
        depth_goal: torch.Tensor,
    ) -> torch.Tensor:
        p = depth_live[:, 0, 0:4].double() - 10.0
        b = depth_goal[:, 0, 0:4].double() - 10.0
        c, s = torch.cos(p[:, 3]), torch.sin(p[:, 3])
        dx, dy, dz = b[:, 0] - p[:, 0], b[:, 1] - p[:, 1], b[:, 2] - p[:, 2]
        dth = (
            torch.remainder(b[:, 3] - p[:, 3] + 3.141592653589793, 2 * 3.141592653589793)
            - 3.141592653589793
        )
        return torch.stack([c * dx + s * dy, -s * dx + c * dy, dz, dth], dim=1).float()


class NoGoalAlign(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.register_buffer("target", torch.tensor(NOGOAL_TARGET, dtype=torch.float64))

    def forward(
        self,
        rgb_live: torch.Tensor,
        depth_live: torch.Tensor,
        rgb_goal: torch.Tensor,
        depth_goal: torch.Tensor,
    ) -> torch.Tensor:
        p = depth_live[:, 0, 0:4].double() - 10.0
        b = self.target.expand_as(p)
        c, s = torch.cos(p[:, 3]), torch.sin(p[:, 3])
        dx, dy, dz = b[:, 0] - p[:, 0], b[:, 1] - p[:, 1], b[:, 2] - p[:, 2]
        dth = (
            torch.remainder(b[:, 3] - p[:, 3] + 3.141592653589793, 2 * 3.141592653589793)
            - 3.141592653589793
        )
        return torch.stack([c * dx + s * dy, -s * dx + c * dy, dz, dth], dim=1).float()


class StillAlign(torch.nn.Module):
    def forward(
        self,
        rgb_live: torch.Tensor,
        depth_live: torch.Tensor,
        rgb_goal: torch.Tensor,
        depth_goal: torch.Tensor,
    ) -> torch.Tensor:
        return torch.zeros(depth_live.shape[0], 4)


class Descend(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.vz = POLICY_TWIST_VZ

    def forward(self, rgb: torch.Tensor, depth: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        b = depth.shape[0]
        twist = torch.zeros(b, 6)
        twist[:, 2] = self.vz
        return twist, torch.zeros(b, 1)


class OneHot(torch.nn.Module):
    def __init__(self, k: int):
        super().__init__()
        self.k = k

    def forward(self, rgb: torch.Tensor, depth: torch.Tensor) -> torch.Tensor:
        idx = torch.round(depth[:, 0, 4]).long() - 1
        f = torch.nn.functional.one_hot(idx.clamp(0, self.k - 1), self.k).float() + 0.01
        return torch.nn.functional.normalize(f, dim=1)


def main() -> None:
    out, size, k = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
    write_model(Align(), out / "align", "alignment", size, *alignment_io(size), config_hash="test")
    write_model(
        OneHot(k),
        out / "encoder",
        "encoder",
        size,
        *encoder_io(size, k),
        encoder={"name": "onehot", "weights_hash": "0123456789abcdef0123", "dim": k},
        config_hash="test",
    )
    no_goal = {"goal_conditioned": False}
    io = alignment_io(size)
    write_model(NoGoalAlign(), out / "align_nogoal", "alignment", size, *io, extra=no_goal)
    write_model(StillAlign(), out / "align_still", "alignment", size, *io, extra=no_goal)
    for name, method in (("policy_bc", "bc"), ("policy_guapo", "bc-guapo")):
        policy = {"policy": {"method": method, "dt": 0.05}}
        write_model(Descend(), out / name, "policy", size, *policy_io(size), extra=policy)


if __name__ == "__main__":
    main()
