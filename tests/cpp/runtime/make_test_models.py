"""Writes two tiny TorchScript models with manifests for the runtime's tests (real LibTorch
loads them): an alignment model computing d^E analytically from the poses the test robot
encodes in depth[0, 0:4] (+10 offset), and an encoder giving the one-hot of the object id in
depth[0, 4]. Usage: make_test_models.py OUT_DIR SIZE NUM_OBJECTS"""

import hashlib
import json
import sys
from pathlib import Path

import torch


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


def spec(name, dtype, shape):
    return {"name": name, "dtype": dtype, "shape": shape}


def write(module, out: Path, kind: str, size: int, encoder=None, inputs=None, outputs=None):
    out.mkdir(parents=True, exist_ok=True)
    torch.jit.script(module).save(str(out / "model.ts"))
    manifest = {
        "format": "rarbot.model",
        "kind": kind,
        "name": out.name,
        "artifact": "model.ts",
        "sha256": hashlib.sha256((out / "model.ts").read_bytes()).hexdigest(),
        "config_hash": "test",
        "image_size": [size, size],
        "inputs": inputs,
        "outputs": outputs,
    }
    if encoder:
        manifest["encoder"] = encoder
    (out / "manifest.json").write_text(json.dumps(manifest, indent=2))


def main() -> None:
    out, size, k = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
    rgb, depth = ["B", size, size, 3], ["B", size, size]
    write(
        Align(),
        out / "align",
        "alignment",
        size,
        inputs=[
            spec("rgb_live", "uint8", rgb),
            spec("depth_live", "float32", depth),
            spec("rgb_goal", "uint8", rgb),
            spec("depth_goal", "float32", depth),
        ],
        outputs=[spec("displacement", "float32", ["B", 4])],
    )
    write(
        OneHot(k),
        out / "encoder",
        "encoder",
        size,
        encoder={"name": "onehot", "weights_hash": "0123456789abcdef0123", "dim": k},
        inputs=[spec("rgb", "uint8", rgb), spec("depth", "float32", depth)],
        outputs=[spec("features", "float32", ["B", k])],
    )


if __name__ == "__main__":
    main()
