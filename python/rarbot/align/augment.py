"""Training-time augmentation of alignment batches (compact CNN; frozen features are cached).

Why camera turns: the near half of Algorithm 1's poses keeps the yaw within ~20 degrees of b^W,
and from the far half the object is small, so no close-up view ever showed the object turned far
from its bottleneck yaw, and the network, having to be told a mug's handle is on the wrong side,
was not. Turning the camera about its own optical axis turns the image about its centre and
changes nothing else (depth is distance along the axis), so a live image turned by any angle is an
exact view from a known pose: the end-effector swung around the camera.

Why background swap: during collection (Algorithm 1) the object stays put, so the table texture
is as informative of d^E as the object; a network trained on it servos to where the table looked
right and misses the object once it is placed elsewhere. Replacing each image's background (every
pixel at the table depth or deeper) with another image's background, flipped and rotated, makes
the table carry no information, so the object must.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F

from rarbot.align.dataset import TABLE_TOLERANCE_M
from rarbot.align.frames import poses_from_labels

# The image turns the opposite way to the camera's yaw: a downward-looking camera sees the world
# mirrored relative to the view from above (checked against renders: test_align_camera_turn.py).
IMAGE_TURN_PER_CAMERA_TURN = -1.0


def turn_images(
    rgb: torch.Tensor, depth: torch.Tensor, alpha: torch.Tensor, table: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """The views after turning the camera by alpha [B] (rad) about its optical axis: rgb
    [B,H,W,3] (uint8 or float 0..255) and depth [B,H,W] turned about the image centre (see
    _warp for the corners that come from outside the old view)."""
    b, h, w = depth.shape
    a = IMAGE_TURN_PER_CAMERA_TURN * alpha.to(torch.float32)
    c, s = torch.cos(a), torch.sin(a)
    theta = torch.zeros(b, 2, 3)
    # affine_grid maps output to input coordinates (x right, y down, in [-1, 1]); square pixels
    theta[:, 0, 0], theta[:, 0, 1] = c, -s * h / w
    theta[:, 1, 0], theta[:, 1, 1] = s * w / h, c
    return _warp(rgb, depth, theta, table)


def zoom_images(
    rgb: torch.Tensor, depth: torch.Tensor, scale: torch.Tensor, table: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """The views of a world stretched horizontally by scale [B] (frames.stretch_laterally):
    images magnified by scale about the centre (the principal point), depth values unchanged
    (a downward camera measures depth vertically); see _warp for what comes from outside."""
    b = depth.shape[0]
    theta = torch.zeros(b, 2, 3)
    inv = 1.0 / scale.to(torch.float32)
    theta[:, 0, 0], theta[:, 1, 1] = inv, inv
    return _warp(rgb, depth, theta, table)


def _warp(
    rgb: torch.Tensor, depth: torch.Tensor, theta: torch.Tensor, table: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """rgb and depth resampled through the affine map theta [B,2,3] (output -> input, in
    affine_grid's coordinates). Pixels from outside the old view are filled as table: depth
    `table` [B] (the table is a plane at constant depth under a downward camera), colour
    mirrored from inside (background swap may repaint them); NaN table depths leave them at the
    nearest pixel's depth."""
    b, h, w = depth.shape
    grid = F.affine_grid(theta, (b, 1, h, w), align_corners=False)
    x = rgb.permute(0, 3, 1, 2).float()
    out_rgb = F.grid_sample(x, grid, "bilinear", "reflection", align_corners=False)
    d = depth.unsqueeze(1)
    out_d = F.grid_sample(d, grid, "nearest", "border", align_corners=False)[:, 0]
    inside = F.grid_sample(torch.ones_like(d), grid, "nearest", "zeros", align_corners=False)[:, 0]
    t = table.to(torch.float32).view(-1, 1, 1).expand_as(out_d)
    out_d = torch.where((inside < 0.5) & torch.isfinite(t), t, out_d)
    return _like(out_rgb.permute(0, 2, 3, 1), rgb), out_d


def random_turns(n: int, prob: float, gen: torch.Generator) -> torch.Tensor:
    """Angle per image: uniform in [-pi, pi) with probability prob, else 0."""
    turn = torch.rand(n, generator=gen) < prob
    return torch.where(turn, (torch.rand(n, generator=gen) * 2 - 1) * math.pi, torch.zeros(n))


def random_scales(n: int, prob: float, max_scale: float, gen: torch.Generator) -> torch.Tensor:
    """Scale per pair: log-uniform in [1/max_scale, max_scale] with probability prob, else 1."""
    on = torch.rand(n, generator=gen) < prob
    k = torch.exp((torch.rand(n, generator=gen) * 2 - 1) * math.log(max_scale))
    return torch.where(on, k, torch.ones(n))


def recolour_objects(
    rgb_live: torch.Tensor,
    mask_live: torch.Tensor,
    rgb_goal: torch.Tensor,
    mask_goal: torch.Tensor,
    prob: float,
    gen: torch.Generator,
) -> tuple[torch.Tensor, torch.Tensor]:
    """With probability prob per pair, the object pixels (masks [B,H,W], True = object) of live
    and goal get the same random colour map: a permutation of the RGB channels and a gain per
    channel in [0.6, 1.4]. Under white light a diffuse surface's colour is its albedo times the
    shading, channel by channel, so this is another paint on the same shape, seen the same way
    in both images (a different colour in the two would be a different object)."""
    b = rgb_live.shape[0]
    on = torch.rand(b, generator=gen) < prob
    if not bool(on.any()):
        return rgb_live, rgb_goal
    perm = torch.argsort(torch.rand(b, 3, generator=gen), dim=1)
    gain = 0.6 + 0.8 * torch.rand(b, 1, 1, 3, generator=gen)

    def paint(rgb, mask):
        x = rgb.float()
        mapped = (torch.gather(x, 3, perm.view(b, 1, 1, 3).expand_as(x)) * gain).clamp(0, 255)
        use = (mask & on.view(-1, 1, 1)).unsqueeze(-1)
        return _like(torch.where(use, mapped, x), rgb)

    return paint(rgb_live, mask_live), paint(rgb_goal, mask_goal)


def reverse_pairs(images, labels, table_live, table_goal, prob: float, gen: torch.Generator):
    """Rows of a batch, each with probability prob, given the other way round: the goal image as
    live and the live image as goal, labelled with the inverse displacement (the live pose seen
    from the goal's, frames.poses_from_labels), table depths swapped with them. images: (rgb_live,
    depth_live, rgb_goal, depth_goal); labels [B,4] numpy (not modified). Returns the seven."""
    rl, dl, rg, dg = images
    flip = torch.rand(len(labels), generator=gen) < prob
    if not bool(flip.any()):
        return rl, dl, rg, dg, labels, table_live, table_goal
    f4, f3 = flip.view(-1, 1, 1, 1), flip.view(-1, 1, 1)
    rl, rg = torch.where(f4, rg, rl), torch.where(f4, rl, rg)
    dl, dg = torch.where(f3, dg, dl), torch.where(f3, dl, dg)
    tl, tg = torch.where(flip, table_goal, table_live), torch.where(flip, table_live, table_goal)
    labels = labels.copy()
    rows = flip.numpy()
    labels[rows] = poses_from_labels(labels[rows])
    return rl, dl, rg, dg, labels, tl, tg


def background_mask(depth: torch.Tensor, table: torch.Tensor) -> torch.Tensor:
    """[B,H,W] True where a pixel is table or beyond (depth >= table - tolerance); all False for
    images whose table depth is unknown (NaN)."""
    known = torch.isfinite(table)
    t = torch.where(known, table, torch.zeros_like(table)).view(-1, 1, 1)
    return (depth >= t - TABLE_TOLERANCE_M) & known.view(-1, 1, 1)


def background_swap(
    rgb: torch.Tensor,
    depth: torch.Tensor,
    table: torch.Tensor,
    prob: float,
    gen: torch.Generator,
) -> tuple[torch.Tensor, torch.Tensor]:
    """rgb [B,H,W,3] (uint8, or float in 0..255), depth f32 [B,H,W], table f32 [B] (NaN = unknown). Each image, with
    probability `prob`, gets the background of another image of the batch (its objects painted
    over with its mean background colour and the table depth), rotated by k*90 degrees and
    flipped; depth beyond the table keeps its offset from the table (the floor stays the floor)."""
    b = rgb.shape[0]
    if b < 2 or prob <= 0:
        return rgb, depth
    bg = background_mask(depth, table)
    has_bg = bg.flatten(1).any(1)
    if not bool(has_bg.any()):
        return rgb, depth
    t = torch.where(torch.isfinite(table), table, torch.zeros_like(table)).view(-1, 1, 1)
    candidates = torch.nonzero(has_bg).flatten()
    src = candidates[torch.randint(len(candidates), (b,), generator=gen)]
    s_bg = bg[src]
    s_rgb = rgb[src].float()
    count = s_bg.flatten(1).sum(1).clamp_min(1).view(-1, 1, 1, 1)
    mean = (s_rgb * s_bg.unsqueeze(-1)).sum((1, 2), keepdim=True) / count
    s_rgb = torch.where(s_bg.unsqueeze(-1), s_rgb, mean)
    s_depth = torch.where(s_bg, depth[src] - t[src], torch.zeros_like(depth))
    k = int(torch.randint(4, (1,), generator=gen))
    s_rgb = torch.rot90(s_rgb, k, (1, 2))
    s_depth = torch.rot90(s_depth, k, (1, 2))
    if bool(torch.rand(1, generator=gen) < 0.5):
        s_rgb, s_depth = s_rgb.flip(2), s_depth.flip(2)
    apply = bg & (torch.rand(b, generator=gen) < prob).view(-1, 1, 1) & has_bg.view(-1, 1, 1)
    out_rgb = torch.where(apply.unsqueeze(-1), _like(s_rgb, rgb), rgb)
    out_depth = torch.where(apply, s_depth + t, depth)
    return out_rgb, out_depth


def colour_and_noise(
    rgb: torch.Tensor,
    depth: torch.Tensor,
    jitter: float,
    depth_noise_m: float,
    gen: torch.Generator,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-image brightness/contrast jitter and additive depth noise."""
    b = rgb.shape[0]
    x = rgb.float()
    gain = 1 + jitter * (2 * torch.rand(b, 1, 1, 1, generator=gen) - 1)
    bias = 255 * jitter * (2 * torch.rand(b, 1, 1, 1, generator=gen) - 1)
    x = (x * gain + bias).clamp(0, 255)
    depth = depth + depth_noise_m * torch.randn(depth.shape, generator=gen)
    return _like(x, rgb), depth


def _like(x: torch.Tensor, ref: torch.Tensor) -> torch.Tensor:
    """Float image x in the dtype of ref (uint8 images are rounded; training on pre-pooled
    float images keeps them float)."""
    return x.round().to(torch.uint8) if ref.dtype == torch.uint8 else x.to(ref.dtype)


def augment_batch(inputs, table_live, table_goal, cfg, gen: torch.Generator):
    """(rgb_live, depth_live, rgb_goal, depth_goal) -> augmented copy (labels unchanged).

    One object recolouring of live and goal together, background swap on live and goal
    independently, colour jitter and depth noise on the live
    image, and one random shift of live and goal together (a shift of one image alone would move
    the apparent camera by a few millimetres and corrupt the label at the precision that matters).
    """
    a = cfg.augment
    rl, dl, rg, dg = inputs
    if a.recolour > 0:
        rl, rg = recolour_objects(
            rl,
            ~background_mask(dl, table_live),
            rg,
            ~background_mask(dg, table_goal),
            a.recolour,
            gen,
        )
    if a.background_swap > 0:
        rl, dl = background_swap(rl, dl, table_live, a.background_swap, gen)
        rg, dg = background_swap(rg, dg, table_goal, a.background_swap, gen)
    rl, dl = colour_and_noise(rl, dl, a.color_jitter, a.depth_noise_m, gen)
    if a.max_shift_px > 0:
        dx, dy = (
            int(v) for v in torch.randint(-a.max_shift_px, a.max_shift_px + 1, (2,), generator=gen)
        )
        rl, rg = (torch.roll(x, (dy, dx), dims=(1, 2)) for x in (rl, rg))
        dl, dg = (torch.roll(x, (dy, dx), dims=(1, 2)) for x in (dl, dg))
    return rl, dl, rg, dg
