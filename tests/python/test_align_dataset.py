"""Alignment dataset: pairs, splits, label normalisation and bad input."""

import numpy as np
import pytest

from rarbot.align import dataset as D
from rarbot.testing.align_scenes import alignment_demonstration, write_alignment_buffer

SIZE = 32


def demos(n_train=3, n_intra=1, n_obs=10):
    out = []
    for i in range(n_train + n_intra):
        d = alignment_demonstration(i, n_obs, SIZE, "train" if i < n_train else "intra")
        out.append(D.from_demonstration(f"demo_{i:05d}", d, SIZE))
    return out


def test_splits_are_deterministic_disjoint_and_by_object():
    ds = demos()
    a = D.make_splits(ds, ["train"], ["intra"], 0.0, 0.2, seed=3)
    b = D.make_splits(ds, ["train"], ["intra"], 0.0, 0.2, seed=3)
    c = D.make_splits(ds, ["train"], ["intra"], 0.0, 0.2, seed=4)
    for k in a.splits:
        np.testing.assert_array_equal(a[k], b[k])
    assert not np.array_equal(a[D.SPLIT_VAL_POSE], c[D.SPLIT_VAL_POSE])
    train = {tuple(r) for r in a[D.SPLIT_TRAIN]}
    pose = {tuple(r) for r in a[D.SPLIT_VAL_POSE]}
    assert train.isdisjoint(pose) and len(train) + len(pose) == 30 and len(pose) == 6
    assert {int(i) for i, _ in a[D.SPLIT_VAL_OBJECT]} == {3}  # the intra demonstration, all poses
    assert len(a[D.SPLIT_VAL_OBJECT]) == 10


def test_object_fraction_holdout_when_no_intra_split():
    ds = demos(n_train=4, n_intra=0)
    s = D.make_splits(ds, ["train"], ["intra"], 0.25, 0.1, seed=0)
    held = {ds[i].object_id for i, _ in s[D.SPLIT_VAL_OBJECT]}
    trained = {ds[i].object_id for i, _ in s[D.SPLIT_TRAIN]}
    assert len(held) == 1 and held.isdisjoint(trained)


def test_theta_wrapped_and_label_stats():
    d = alignment_demonstration(0, 4, SIZE)
    d.obs_label[0, 3] = 3 * np.pi / 2
    a = D.from_demonstration("x", d, SIZE)
    assert np.isclose(a.labels[0, 3], -np.pi / 2)
    assert np.all((a.labels[:, 3] >= -np.pi) & (a.labels[:, 3] < np.pi))
    st = D.LabelStats.fit(a.labels)
    assert st.mean.shape == (4,) and np.all(st.std > 0)


def test_errors_in_physical_units():
    t, r = D.errors_physical(np.array([[0.003, 0.004, 0, np.radians(359.0)]]), np.zeros((1, 4)))
    assert np.isclose(t[0], 5.0) and np.isclose(r[0], 1.0)


def test_missing_bottleneck_is_a_clear_error():
    d = alignment_demonstration(0, 4, SIZE)
    d.bottleneck_rgb = None
    with pytest.raises(D.AlignDataError, match="missing bottleneck observation"):
        D.from_demonstration("demo_00000", d, SIZE)


@pytest.mark.parametrize(
    "field,value,match",
    [
        ("obs_depth", "nan", "NaN or Inf"),
        ("obs_depth", "inf", "NaN or Inf"),
        ("obs_rgb", "float", "expected uint8"),
        ("bottleneck_depth", "size", "expected float32"),
    ],
)
def test_bad_arrays_name_the_field(field, value, match):
    d = alignment_demonstration(0, 4, SIZE)
    arr = getattr(d, field)
    if value == "nan":
        arr[0, 0, 0] = np.nan
    elif value == "inf":
        arr[1, 2, 3] = np.inf
    elif value == "float":
        setattr(d, field, arr.astype(np.float32))
    elif value == "size":
        setattr(d, field, arr[:-1])
    with pytest.raises(D.AlignDataError, match=match) as e:
        D.from_demonstration("demo_00000", d, SIZE)
    assert "demo_00000" in str(e.value)


def test_wrong_image_size_is_rejected():
    d = alignment_demonstration(0, 4, SIZE)
    with pytest.raises(D.AlignDataError, match=r"expected uint8 \(64, 64, 3\)"):
        D.from_demonstration("demo_00000", d, 64)


def test_empty_buffer_and_no_training_demos(tmp_path):
    from rarbot.buffer import MemoryBuffer

    MemoryBuffer.create(tmp_path / "empty")
    with pytest.raises(D.AlignDataError, match="no demonstrations"):
        D.load_buffer_demos(tmp_path / "empty", ["train"], SIZE, progress=False)
    with pytest.raises(D.AlignDataError, match="buffer is empty"):
        D.make_splits([], ["train"], [], 0.0, 0.1, 0)
    write_alignment_buffer(tmp_path / "b", num_train=1, num_intra=1, num_observations=3, size=SIZE)
    loaded = D.load_buffer_demos(tmp_path / "b", ["train", "intra"], SIZE, progress=False)
    assert [d.split for d in loaded] == ["train", "intra"] and all(d.sha256 for d in loaded)
    with pytest.raises(D.AlignDataError, match="to train on"):
        D.make_splits([loaded[1]], ["train"], ["intra"], 0.0, 0.1, 0)


def test_theta_encoding_has_no_seam_at_pi():
    import torch

    from rarbot.align.model import decode

    labels = np.array(
        [[0.01, 0.02, 0.03, np.pi - 1e-3], [0.0, 0.0, 0.0, -np.pi + 1e-3], [0.1, -0.1, 0.2, 0.5]]
    )
    st = D.LabelStats.fit(labels)
    y = st.encode(labels)
    assert y.shape == (3, 5)
    # the targets of +-(pi - eps) are neighbours, not 2 pi apart
    assert np.linalg.norm(y[0, 3:] - y[1, 3:]) < 3e-3
    np.testing.assert_allclose(st.decode(y), labels, atol=1e-12)
    t = decode(torch.tensor(y, dtype=torch.float64), torch.tensor(st.mean), torch.tensor(st.std))
    np.testing.assert_allclose(t.numpy(), labels, atol=1e-9)
