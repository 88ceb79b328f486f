"""Reversed pairs: the displacement algebra, the antisymmetric module (model.reverse_average)
and the reversed training pairs (augment.reverse_pairs)."""

import warnings

import numpy as np
import pytest
import torch

from align_helpers import SIZE, tiny
from rarbot.align.augment import reverse_pairs
from rarbot.align.config import AlignConfig
from rarbot.align.export import example_inputs, script_network
from rarbot.align.frames import poses_from_labels, relative_labels
from rarbot.align.model import (
    average_with_reversed,
    build_network,
    compose_displacements,
    halfway_displacement,
    inverse_displacement,
)


def random_displacements(n, seed, max_turn=np.pi):
    g = np.random.default_rng(seed)
    d = np.column_stack([g.normal(0, 0.1, (n, 3)), g.uniform(-max_turn, max_turn, n)])
    return torch.from_numpy(d)


def test_displacement_algebra_matches_the_pose_frames():
    p, q, r = (random_displacements(50, s).numpy() for s in (1, 2, 3))
    pq, qr, pr = relative_labels(p, q), relative_labels(q, r), relative_labels(p, r)
    got = compose_displacements(torch.from_numpy(pq), torch.from_numpy(qr)).numpy()
    assert np.allclose(got, pr, atol=1e-12)
    assert np.allclose(inverse_displacement(torch.from_numpy(pq)).numpy(), relative_labels(q, p))
    assert np.allclose(poses_from_labels(pq), relative_labels(q, p))
    m = random_displacements(50, 4)
    h = halfway_displacement(m)
    assert float(h[:, 3].abs().max()) <= np.pi / 2 + 1e-12
    assert torch.allclose(compose_displacements(h, h), m, atol=1e-12)


def test_average_with_reversed_is_antisymmetric_and_zero_for_identical_views():
    a, b = random_displacements(40, 5, 1.5), random_displacements(40, 6, 1.5)
    ab, ba = average_with_reversed(a, b), average_with_reversed(b, a)
    assert torch.allclose(ba, inverse_displacement(ab), atol=1e-12)
    # consistent estimates are kept, a bias of f(x, x) != 0 cancels
    assert torch.allclose(average_with_reversed(a, inverse_displacement(a)), a, atol=1e-12)
    assert float(average_with_reversed(a, a).abs().max()) < 1e-12
    # halfway: the result is as far from each estimate (in turn and in height)
    mid = average_with_reversed(a, b)
    back = inverse_displacement(b)
    assert torch.allclose(mid[:, 2] - a[:, 2], back[:, 2] - mid[:, 2], atol=1e-12)


@pytest.mark.parametrize(
    "backbone, model",
    [
        ("compact-cnn", {}),
        ("compact-cnn", {"input_size": 16, "fine_radius_m": 0.05, "fine_switch_m": 0.03}),
        ("resnet18-frozen", {}),
    ],
)
def test_reverse_averaged_module_is_antisymmetric_in_torchscript(backbone, model):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the frozen backbone has random features here
        net, _ = build_network(tiny(backbone, reverse_average=True, **model))
        plain_net, _ = build_network(tiny(backbone, reverse_average=False, **model))
    net.label_mean.copy_(torch.tensor([0.01, 0.02, -0.01, 0.0]))
    net.label_std.copy_(torch.tensor([0.05, 0.05, 0.05, 1.0]))
    with torch.no_grad():  # cos(theta) up: turns of well under 90 degrees, as a trained net's
        for m in net.modules():
            if isinstance(m, torch.nn.Linear) and m.out_features == 5:
                m.bias[4] += 3.0
    ts = script_network(net.eval())
    rl, dl, rg, dg = example_inputs(SIZE, batch=3)
    with torch.no_grad():
        eager, scripted = net(rl, dl, rg, dg), ts(rl, dl, rg, dg)
        swapped = ts(rg, dg, rl, dl)
        same = ts(rl, dl, rl, dl)
        plain_net.load_state_dict(net.state_dict())
        plain_same = plain_net.eval()(rl, dl, rl, dl)
    assert float((eager - scripted).abs().max()) <= 1e-5
    assert float((swapped.double() - inverse_displacement(scripted.double())).abs().max()) < 1e-5
    assert float(same.abs().max()) < 1e-6
    # the same weights without the reversal: identical views are not zero (what it fixes)
    assert float(plain_same.abs().max()) > 1e-3


def test_reverse_pairs_swaps_images_tables_and_inverts_labels():
    g = torch.Generator().manual_seed(0)
    b = 64
    rl = torch.randint(0, 256, (b, 4, 4, 3), dtype=torch.uint8, generator=g)
    rg = torch.randint(0, 256, (b, 4, 4, 3), dtype=torch.uint8, generator=g)
    dl, dg = torch.rand(b, 4, 4, generator=g), torch.rand(b, 4, 4, generator=g)
    tl, tg = torch.rand(b, generator=g), torch.rand(b, generator=g)
    live_in_goal = random_displacements(b, 7).numpy()  # live poses in the goal's frame
    lab = relative_labels(live_in_goal, np.zeros((b, 4)))  # d^E(live -> goal)
    before = lab.copy()
    out = reverse_pairs((rl, dl, rg, dg), lab, tl, tg, 0.5, torch.Generator().manual_seed(3))
    orl, odl, org, odg, olab, otl, otg = out
    assert np.array_equal(lab, before)  # the caller's labels are not modified
    flipped = ~np.all(np.isclose(olab, lab), axis=1)
    assert 16 < flipped.sum() < 48
    f = torch.from_numpy(flipped)
    assert torch.equal(orl[f], rg[f]) and torch.equal(org[f], rl[f])
    assert torch.equal(odl[f], dg[f]) and torch.equal(odg[f], dl[f])
    assert torch.equal(otl[f], tg[f]) and torch.equal(otg[f], tl[f])
    assert torch.equal(orl[~f], rl[~f]) and torch.equal(otl[~f], tl[~f])
    # the live pose seen from the goal's, and reversing twice gives the pair back
    assert np.allclose(olab[flipped], relative_labels(np.zeros((b, 4)), live_in_goal)[flipped])
    assert np.allclose(poses_from_labels(olab[flipped]), lab[flipped])
    none = reverse_pairs((rl, dl, rg, dg), lab, tl, tg, 0.0, g)
    assert none[0] is rl and none[4] is lab


def test_reverse_pairs_probability_is_validated():
    with pytest.raises(ValueError, match=r"augment.reverse_pairs: expected a probability"):
        AlignConfig.from_dict({"augment": {"reverse_pairs": 1.5}})
