"""Writes two tiny TorchScript models with manifests for the runtime's tests (real LibTorch
loads them): an alignment model computing d^E analytically from the poses the test robot
encodes in depth[0, 0:4] (+10 offset), and an encoder giving the one-hot of the object id in
depth[0, 4]. Usage: make_test_models.py OUT_DIR SIZE NUM_OBJECTS (the manifests are written by
rarbot.runtime.standin_models.write_model, imported from this checkout)."""

import sys
from pathlib import Path

import torch

# Runs stand-alone (ctest, pytest: `python make_test_models.py ...`), installed package or not.
sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "python"))
from rarbot.runtime.standin_models import alignment_io, encoder_io, write_model  # noqa: E402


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


if __name__ == "__main__":
    main()
