"""The alignment network f_theta(o_live, o_goal) -> d^E (paper Sec. III-C-2).

Two families, one TorchScript contract (docs/architecture.md):
    forward(rgb_live u8[B,H,W,3], depth_live f32[B,H,W], rgb_goal u8[B,H,W,3], depth_goal f32[B,H,W])
        -> f32[B,4]  (x, y, z metres, theta radians; yaw frame of the live end-effector pose)
Preprocessing and label de-normalisation are inside the module.

- FrozenAlignmentNetwork (the paper): the RGB of each image through a frozen pretrained
  backbone (feature map average-pooled to PxP, so the layout the displacement depends on is
  kept), the depth downsampled to SxS, concatenated per image, live and goal concatenated,
  centred with training-set means and scaled by one factor per group (features, depth), which
  brings depth to the range of the features, an MLP -> 4 normalised outputs.
- CompactAlignmentNetwork: a small CNN trained from scratch on goal + live stacked (8 channels).

goal_conditioned False (ModelConfig; BC-GUAPO's aligner, paper Sec. IV-A): f(o_live), the live
image alone (the frozen head's input is features(live), the compact CNN's 4 channels); forward()
keeps the four inputs and neither checks nor reads the goal ones.

Both derive from AlignmentModule, which holds the one contract forward() (input checks, then
forward_normalised of the subclass, then decode).

theta: the network predicts (sin theta, cos theta) and the module returns atan2 of them, so there
is no discontinuity at +-pi (collected starts can be yawed by more than 90 degrees from b^W);
x, y, z are normalised with training-set mean and std. The heads have NUM_OUTPUTS = 5 raw outputs
(x, y, z normalised, sin, cos); forward() returns the 4 physical values.

camera_frame (ModelConfig): the heads predict the wrist camera's displacement in its own frame
and forward() converts it to the end-effector's (displacement(), offset camera_xy).

reverse_average (ModelConfig): forward() runs every pair both ways in one batch and returns
average_with_reversed of the two, an exactly antisymmetric f (f(goal, live) = f(live, goal)^-1).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from rarbot.align.backbones import Backbone
from rarbot.align.dataset import TABLE_TOLERANCE_M


def _check_inputs(rgb: torch.Tensor, depth: torch.Tensor, h: int, w: int, what: str) -> None:
    if rgb.dtype != torch.uint8:
        raise RuntimeError("rgb_" + what + ": expected dtype uint8")
    if depth.dtype != torch.float32:
        raise RuntimeError("depth_" + what + ": expected dtype float32")
    if rgb.dim() != 4 or rgb.size(1) != h or rgb.size(2) != w or rgb.size(3) != 3:
        raise RuntimeError("rgb_" + what + ": expected shape [B," + str(h) + "," + str(w) + ",3]")
    if depth.dim() != 3 or depth.size(0) != rgb.size(0) or depth.size(1) != h or depth.size(2) != w:
        raise RuntimeError(
            "depth_" + what + ": expected shape [B," + str(h) + "," + str(w) + "] with B of rgb"
        )
    if not bool(torch.isfinite(depth).all()):
        raise RuntimeError("depth_" + what + ": contains NaN or Inf")


NUM_OUTPUTS = 5  # x, y, z (normalised), sin(theta), cos(theta); spelled 5 in scripted code


def decode(y: torch.Tensor, mean: torch.Tensor, std: torch.Tensor) -> torch.Tensor:
    """Raw head outputs [B,5] -> d^E [B,4] in metres and radians."""
    xyz = y[:, :3] * std[:3] + mean[:3]
    theta = torch.atan2(y[:, 3], y[:, 4])
    return torch.cat([xyz, theta.unsqueeze(1)], dim=1)


def inverse_displacement(d: torch.Tensor) -> torch.Tensor:
    """d^E(p -> q) [B,4] -> d^E(q -> p): theta -> -theta, xyz -> -R_z(-theta) xyz (the torch twin
    of frames.poses_from_labels)."""
    th = -d[:, 3]
    c, s = torch.cos(th), torch.sin(th)
    x = -(c * d[:, 0] - s * d[:, 1])
    y = -(s * d[:, 0] + c * d[:, 1])
    return torch.stack([x, y, -d[:, 2], th], dim=1)


def compose_displacements(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """a then b [B,4] (b expressed in a's end frame): the 4-DoF transform a * b."""
    c, s = torch.cos(a[:, 3]), torch.sin(a[:, 3])
    x = a[:, 0] + c * b[:, 0] - s * b[:, 1]
    y = a[:, 1] + s * b[:, 0] + c * b[:, 1]
    th = a[:, 3] + b[:, 3]
    th = torch.atan2(torch.sin(th), torch.cos(th))
    return torch.stack([x, y, a[:, 2] + b[:, 2], th], dim=1)


def halfway_displacement(m: torch.Tensor) -> torch.Tensor:
    """The square root h of m [B,4] (h * h = m): half the turn (|angle| <= pi / 2), half the
    height, and the (x, y) that turned by half the angle and added to itself makes m's."""
    half = 0.5 * torch.atan2(torch.sin(m[:, 3]), torch.cos(m[:, 3]))
    c, s = torch.cos(half), torch.sin(half)
    det = 2.0 + 2.0 * c  # det(I + R(half)) >= 2 for |half| <= pi / 2
    x = ((1.0 + c) * m[:, 0] + s * m[:, 1]) / det
    y = (-s * m[:, 0] + (1.0 + c) * m[:, 1]) / det
    return torch.stack([x, y, 0.5 * m[:, 2], half], dim=1)


def camera_to_end_effector(d: torch.Tensor, camera_xy: torch.Tensor) -> torch.Tensor:
    """The camera's displacement d^C [B,4] (frames.end_effector_to_camera) -> d^E = C d^C C^-1:
    (x, y) gains (I - R(theta)) c, the swing of the end-effector around its camera."""
    c, s = torch.cos(d[:, 3]), torch.sin(d[:, 3])
    x = d[:, 0] + camera_xy[0] - (c * camera_xy[0] - s * camera_xy[1])
    y = d[:, 1] + camera_xy[1] - (s * camera_xy[0] + c * camera_xy[1])
    return torch.stack([x, y, d[:, 2], d[:, 3]], dim=1)


def average_with_reversed(forward: torch.Tensor, reversed_: torch.Tensor) -> torch.Tensor:
    """The geometric mean of A = f(live, goal) [B,4] and the inverse of B = f(goal, live) [B,4]:
    A * sqrt(A^-1 * B^-1), halfway between the two estimates of the same transform. It is exactly
    antisymmetric (swapping live and goal gives the inverse), so two identical images give
    exactly zero whatever the network (when it turns them by less than 90 degrees; a plain mean
    would leave (I - R(-theta)) t / 2)."""
    a_inv = inverse_displacement(forward)
    gap = compose_displacements(a_inv, inverse_displacement(reversed_))
    return compose_displacements(forward, halfway_displacement(gap))


def mlp(in_dim: int, hidden: list[int], out_dim: int, dropout: float) -> nn.Sequential:
    layers: list[nn.Module] = []
    d = in_dim
    for h in hidden:
        layers += [nn.Linear(d, h), nn.ReLU(inplace=True)]
        if dropout > 0:
            layers.append(nn.Dropout(dropout))
        d = h
    layers.append(nn.Linear(d, out_dim))
    return nn.Sequential(*layers)


class FrozenImageEncoder(nn.Module):
    """One RGB-D image -> [feature map pooled PxP | depth pooled SxS], flattened. Frozen."""

    def __init__(
        self,
        backbone: Backbone,
        feature_pool: int,
        depth_size: int,
        image_size: int,
        mask_table: bool = False,
        table_quantile: float = 0.8,
    ):
        super().__init__()
        self.mask_table = mask_table
        self.table_quantile = table_quantile
        self.table_tolerance = TABLE_TOLERANCE_M
        self.trunk = backbone.trunk
        self.register_buffer("mean", torch.tensor(backbone.mean).view(1, 3, 1, 1) * 255.0)
        self.register_buffer("std", torch.tensor(backbone.std).view(1, 3, 1, 1) * 255.0)
        self.feature_pool = feature_pool
        self.depth_size = depth_size
        self.image_size = image_size
        self.dim = backbone.channels * feature_pool * feature_pool + depth_size * depth_size
        for p in self.parameters():
            p.requires_grad_(False)
        self.eval()

    def forward(self, rgb: torch.Tensor, depth: torch.Tensor) -> torch.Tensor:
        x = (rgb.permute(0, 3, 1, 2).float() - self.mean) / self.std
        if self.mask_table:
            # a downward camera sees the table as a plane at one depth, the largest share of
            # the view; it and whatever is deeper (the floor) become the mean colour (0 here)
            flat = depth.flatten(1)
            k = max(1, min(flat.shape[1], int(self.table_quantile * flat.shape[1])))
            table = flat.kthvalue(k, dim=1).values.view(-1, 1, 1, 1)
            x = x * (depth.unsqueeze(1) < table - self.table_tolerance).to(x.dtype)
        f = F.adaptive_avg_pool2d(self.trunk(x), self.feature_pool).flatten(1)
        d = F.adaptive_avg_pool2d(depth.unsqueeze(1), self.depth_size).flatten(1)
        return torch.cat([f, d], dim=1)


class AlignHead(nn.Module):
    """[features(live) | features(goal)] standardised -> MLP -> raw outputs (see NUM_OUTPUTS).
    goal_conditioned False: features(live) only; f_goal is ignored."""

    def __init__(
        self, feature_dim: int, hidden: list[int], dropout: float, goal_conditioned: bool = True
    ):
        super().__init__()
        self.goal_conditioned = bool(goal_conditioned)
        n = 2 * feature_dim if goal_conditioned else feature_dim
        self.register_buffer("in_mean", torch.zeros(n))
        self.register_buffer("in_std", torch.ones(n))
        self.net = mlp(n, hidden, NUM_OUTPUTS, dropout)

    def set_input_stats(self, mean: torch.Tensor, std: torch.Tensor) -> None:
        """Statistics of the head's whole input ([live | goal], or live alone)."""
        self.in_mean.copy_(mean)
        self.in_std.copy_(std.clamp_min(1e-6))

    def set_image_stats(self, mean: torch.Tensor, std: torch.Tensor) -> None:
        """Statistics of one image's features, used for each image the head sees."""
        if self.goal_conditioned:
            mean, std = torch.cat([mean, mean]), torch.cat([std, std])
        self.set_input_stats(mean, std)

    def forward(self, f_live: torch.Tensor, f_goal: torch.Tensor) -> torch.Tensor:
        x = torch.cat([f_live, f_goal], dim=1) if self.goal_conditioned else f_live
        return self.net((x - self.in_mean) / self.in_std)


class AlignmentModule(nn.Module):
    """The TorchScript contract shared by every alignment network: checks the four raw inputs,
    runs the subclass's forward_normalised (raw head outputs, NUM_OUTPUTS per row) and decodes
    them to metres and radians with the label statistics stored in the module."""

    def __init__(self, image_size: int):
        super().__init__()
        self.image_size = image_size
        # ModelConfig.reverse_average: forward() also runs each pair reversed (one batch of 2B)
        self.reverse_average = False
        # ModelConfig.camera_frame: the heads predict the camera's displacement, forward()
        # returns the end-effector's (displacement()); camera_xy is set by training
        self.camera_frame = False
        self.register_buffer("camera_xy", torch.zeros(2))
        self.register_buffer("label_mean", torch.zeros(4))
        self.register_buffer("label_std", torch.ones(4))
        # ModelConfig.goal_conditioned: False = f(o_live); the goal inputs are not read (not even
        # checked: a runtime without a goal may pass any placeholder)
        self.goal_conditioned = True

    def forward_normalised(
        self,
        rgb_live: torch.Tensor,
        depth_live: torch.Tensor,
        rgb_goal: torch.Tensor,
        depth_goal: torch.Tensor,
    ) -> torch.Tensor:
        raise NotImplementedError("AlignmentModule subclasses define forward_normalised")

    def forward(
        self,
        rgb_live: torch.Tensor,
        depth_live: torch.Tensor,
        rgb_goal: torch.Tensor,
        depth_goal: torch.Tensor,
    ) -> torch.Tensor:
        _check_inputs(rgb_live, depth_live, self.image_size, self.image_size, "live")
        if not self.goal_conditioned:
            # the live images stand in for the goal ones, which no subclass then reads
            return self.displacement(
                self.forward_normalised(rgb_live, depth_live, rgb_live, depth_live), None
            )
        _check_inputs(rgb_goal, depth_goal, self.image_size, self.image_size, "goal")
        if not self.reverse_average:
            return self.displacement(
                self.forward_normalised(rgb_live, depth_live, rgb_goal, depth_goal), None
            )
        b = rgb_live.size(0)
        both = self.forward_normalised(
            torch.cat([rgb_live, rgb_goal]),
            torch.cat([depth_live, depth_goal]),
            torch.cat([rgb_goal, rgb_live]),
            torch.cat([depth_goal, depth_live]),
        )
        return self.displacement(both[:b], both[b:])

    def displacement(self, y: torch.Tensor, y_reversed: torch.Tensor | None) -> torch.Tensor:
        """Raw outputs of forward_normalised [B,*] (and of the reversed pairs, with
        reverse_average) -> d^E [B,4] as forward() returns it; training's validation uses it too.
        Conjugation by the camera offset commutes with the halfway mean, so the mean is taken in
        the heads' frame and converted once."""
        d = self.decode_outputs(y)
        if y_reversed is not None:
            d = average_with_reversed(d, self.decode_outputs(y_reversed))
        if self.camera_frame:
            d = camera_to_end_effector(d, self.camera_xy)
        return d

    def decode_outputs(self, y: torch.Tensor) -> torch.Tensor:
        """Raw outputs of forward_normalised -> d^E [B,4] in metres and radians."""
        return decode(y[:, :5], self.label_mean, self.label_std)


class FrozenAlignmentNetwork(AlignmentModule):
    def __init__(self, encoder: FrozenImageEncoder, head: AlignHead):
        super().__init__(encoder.image_size)
        self.encoder = encoder
        self.head = head

    def forward_normalised(
        self,
        rgb_live: torch.Tensor,
        depth_live: torch.Tensor,
        rgb_goal: torch.Tensor,
        depth_goal: torch.Tensor,
    ) -> torch.Tensor:
        f_live = self.encoder(rgb_live, depth_live)
        if not self.goal_conditioned:
            return self.head(f_live, f_live)  # the head reads f_live only
        return self.head(f_live, self.encoder(rgb_goal, depth_goal))


class CompactAlignmentNetwork(AlignmentModule):
    """Early fusion: live + goal RGB-D stacked (8 channels), average-pooled to input_size inside
    the module (cost), stride-2 conv blocks (the first optionally a patch_stem x patch_stem
    stride-patch_stem conv), flattened map -> MLP."""

    def __init__(
        self,
        image_size: int,
        channels: list[int],
        hidden: list[int],
        dropout: float,
        input_size: int | None = None,
        fine_switch_m: float = 0.0,
        patch_stem: int = 0,
        goal_conditioned: bool = True,
    ):
        super().__init__(image_size)
        self.goal_conditioned = bool(goal_conditioned)
        self.input_size = image_size if input_size is None else int(input_size)
        layers: list[nn.Module] = []
        c = 8 if goal_conditioned else 4  # live + goal RGB-D stacked, or live alone
        side = self.input_size
        for i, ch in enumerate(channels):
            if i == 0 and patch_stem:  # a learned patch embedding (ModelConfig.patch_stem)
                conv = nn.Conv2d(c, ch, patch_stem, stride=patch_stem)
                side = side // patch_stem
            else:
                conv = nn.Conv2d(c, ch, 3, stride=2, padding=1)
                side = (side + 1) // 2
            layers += [conv, nn.BatchNorm2d(ch), nn.ReLU(inplace=True)]
            c = ch
        self.conv = nn.Sequential(*layers)
        self.head = mlp(c * side * side, hidden, NUM_OUTPUTS, dropout)
        # coarse + fine: a second head on the same features, normalised with the statistics of
        # the pairs near b, used when the coarse prediction is within fine_switch_m of b
        self.fine_switch_m = float(fine_switch_m)
        self.has_fine = fine_switch_m > 0
        self.head_fine = (
            mlp(c * side * side, hidden, NUM_OUTPUTS, dropout) if self.has_fine else nn.Identity()
        )
        self.register_buffer("depth_mean", torch.tensor(0.5))
        self.register_buffer("depth_std", torch.tensor(0.2))
        self.register_buffer("fine_mean", torch.zeros(4))
        self.register_buffer("fine_std", torch.ones(4))

    def one(self, rgb: torch.Tensor, depth: torch.Tensor) -> torch.Tensor:
        r = rgb.permute(0, 3, 1, 2).float() / 255.0 - 0.5
        d = ((depth - self.depth_mean) / self.depth_std).unsqueeze(1)
        return torch.cat([r, d], dim=1)

    def stack(
        self,
        rgb_live: torch.Tensor,
        depth_live: torch.Tensor,
        rgb_goal: torch.Tensor,
        depth_goal: torch.Tensor,
    ) -> torch.Tensor:
        x = self.one(rgb_live, depth_live)
        if self.goal_conditioned:
            x = torch.cat([x, self.one(rgb_goal, depth_goal)], dim=1)
        # training passes images pre-pooled to input_size (dataset.pooled_demo); a pool to the
        # same size is the identity but costs ~7 ms a batch of 64 on 2 cores
        if x.size(-1) != self.input_size or x.size(-2) != self.input_size:
            x = F.adaptive_avg_pool2d(x, self.input_size)
        return x

    def forward_stacked(self, x: torch.Tensor) -> torch.Tensor:
        """[B,5] coarse raw outputs, or [B,10] coarse | fine with the fine head."""
        f = self.conv(x).flatten(1)
        if self.has_fine:
            return torch.cat([self.head(f), self.head_fine(f)], dim=1)
        return self.head(f)

    def decode_outputs(self, y: torch.Tensor) -> torch.Tensor:
        coarse = decode(y[:, :5], self.label_mean, self.label_std)
        if not self.has_fine:
            return coarse
        fine = decode(y[:, 5:], self.fine_mean, self.fine_std)
        near = torch.linalg.vector_norm(coarse[:, :3], dim=1, keepdim=True) < self.fine_switch_m
        return torch.where(near, fine, coarse)

    def forward_normalised(
        self,
        rgb_live: torch.Tensor,
        depth_live: torch.Tensor,
        rgb_goal: torch.Tensor,
        depth_goal: torch.Tensor,
    ) -> torch.Tensor:
        return self.forward_stacked(self.stack(rgb_live, depth_live, rgb_goal, depth_goal))


def build_network(cfg, seed: int | None = None, skip_weights: bool = False):
    """AlignConfig -> (network, info dict with backbone name, weights hash/path, weights_random)."""
    net, info = _build_network(cfg, seed, skip_weights)
    net.reverse_average = bool(cfg.model.reverse_average)
    net.camera_frame = bool(cfg.model.camera_frame)
    info["goal_conditioned"] = bool(cfg.model.goal_conditioned)
    return net, info


def _build_network(cfg, seed: int | None, skip_weights: bool):
    from rarbot.align.backbones import build_backbone

    m = cfg.model
    seed = cfg.train.seed if seed is None else seed
    if m.backbone == "compact-cnn":
        torch.manual_seed(seed)
        net = CompactAlignmentNetwork(
            cfg.image_size,
            list(m.compact_channels),
            list(m.hidden),
            m.dropout,
            m.input_size,
            m.fine_switch_m if m.fine_radius_m else 0.0,
            m.patch_stem,
            m.goal_conditioned,
        )
        return net, {
            "backbone": m.backbone,
            "weights_path": None,
            "weights_hash": "trained",
            "weights_random": False,
        }
    bb = build_backbone(m.backbone, m.weights, seed, skip_weights=skip_weights)
    enc = FrozenImageEncoder(
        bb, m.feature_pool, m.depth_size, cfg.image_size, m.mask_table, m.table_quantile
    )
    torch.manual_seed(seed + 1)
    head = AlignHead(enc.dim, list(m.hidden), m.dropout, m.goal_conditioned)
    net = FrozenAlignmentNetwork(enc, head)
    net.goal_conditioned = bool(m.goal_conditioned)
    return net, {
        "backbone": m.backbone,
        "weights_path": bb.weights_path,
        "weights_hash": bb.weights_hash,
        "weights_random": bb.weights_random,
    }
