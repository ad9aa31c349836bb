"""Semantic features (801): Zernike, FPFH bag of words, colour, curvature, shape."""

from __future__ import annotations

import numpy as np
import pytest

from placer_core.features import (
    N_SEMANTIC,
    SEMANTIC_FAMILIES,
    Cloud,
    FPFHVocabulary,
    SemanticFeaturizer,
    SemanticPair,
    color_histogram,
    curvature_histogram,
    shape_eigen,
    zernike_descriptors,
    zernike_indices,
)


def box_surface(size, n, rng):
    size = np.asarray(size, dtype=float)
    areas = np.array([size[1] * size[2], size[0] * size[2], size[0] * size[1]])
    pts = []
    for ax, k in enumerate(rng.multinomial(n, np.repeat(areas, 2) / (2 * areas.sum())).reshape(3, 2)):
        for s, m in zip((-1.0, 1.0), k, strict=True):
            p = rng.uniform(-0.5, 0.5, (m, 3)) * size
            p[:, ax] = s * size[ax] / 2
            pts.append(p)
    return np.concatenate(pts)


def sphere_surface(r, n, rng):
    v = rng.normal(size=(n, 3))
    return r * v / np.linalg.norm(v, axis=1, keepdims=True)


def random_rotation(rng):
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


def test_zernike_count_and_known_values():
    assert len(zernike_indices(10)) == 36
    rng = np.random.default_rng(0)
    z = zernike_descriptors(sphere_surface(0.05, 4000, rng))
    assert z.shape == (37,)
    # F_00 = 3/(4 pi) * R_00 * |Y_00| = 3 / (8 pi^1.5) for any unit-weight cloud
    assert z[0] == pytest.approx(3 / (8 * np.pi**1.5), rel=1e-9)
    assert z[-1] == pytest.approx(0.05, rel=0.01)  # appended scale (about the sampled centroid)
    # a uniform sphere shell is isotropic: every l >= 2 invariant is ~0 (Monte Carlo noise; l = 1
    # picks up the sampled centroid's offset), while a flat box has a strong quadrupole (2, 2)
    idx = zernike_indices(10)
    l2 = np.array([deg >= 2 for _, deg in idx])
    assert np.abs(z[:-1][l2]).max() < 0.005
    zb = zernike_descriptors(box_surface((0.12, 0.07, 0.03), 4000, rng))
    assert zb[idx.index((2, 2))] > 0.04


def test_zernike_rotation_translation_invariance_and_discrimination():
    rng = np.random.default_rng(1)
    box = box_surface((0.12, 0.07, 0.03), 3000, rng)
    z0 = zernike_descriptors(box)
    for _ in range(3):
        z1 = zernike_descriptors(box @ random_rotation(rng).T + rng.uniform(-3, 3, 3))
        assert np.linalg.norm(z1 - z0) / np.linalg.norm(z0) < 1e-8
    # a resampled box is close, a sphere is far
    z_box2 = zernike_descriptors(box_surface((0.12, 0.07, 0.03), 3000, rng) @ random_rotation(rng).T)
    z_sph = zernike_descriptors(sphere_surface(0.07, 3000, rng))
    same = np.linalg.norm(z_box2[:-1] - z0[:-1])
    assert same / np.linalg.norm(z0[:-1]) < 0.05
    assert np.linalg.norm(z_sph[:-1] - z0[:-1]) > 5 * same
    # density weights: doubling the density of one half barely moves the descriptors
    half = box[box[:, 0] > 0]
    denser = np.concatenate([box, half + rng.normal(0, 1e-4, half.shape)])
    assert np.linalg.norm(zernike_descriptors(denser) - z0) / np.linalg.norm(z0) < 0.03
    assert np.all(zernike_descriptors(np.zeros((0, 3))) == 0)
    assert np.all(np.isfinite(zernike_descriptors(np.zeros((4, 3)))))


def test_color_curvature_eigen_known_answers():
    red = np.tile([1.0, 0.0, 0.0], (10, 1))
    h = color_histogram(red)
    assert h.shape == (46,) and h[5] == 1.0 and h[36 + 3] == 1.0  # hue 0, sat 1; intensity 1/3
    grey = np.tile([0.95, 0.95, 0.95], (4, 1))
    assert color_histogram(grey)[0] == 1.0 and color_histogram(grey)[45] == 1.0
    assert np.all(color_histogram(None) == 0)

    rng = np.random.default_rng(2)
    flat = np.c_[rng.uniform(0, 0.2, (800, 2)), np.zeros(800)]
    c = curvature_histogram(flat)
    assert c.shape == (12,) and c[0] == pytest.approx(1.0)
    noisy = rng.normal(size=(800, 3))  # isotropic neighbourhoods: variation near 1/3
    assert curvature_histogram(noisy) @ np.arange(12) > 5.0  # mean bin well above a plane's 0
    assert np.all(curvature_histogram(flat[:2]) == 0)

    e = shape_eigen(np.c_[rng.uniform(-1, 1, 20000) * 0.3, rng.uniform(-1, 1, 20000) * 0.1, np.zeros(20000)])
    np.testing.assert_allclose(e[:3], [0.09 / 3, 0.01 / 3, 0.0], rtol=0.03, atol=1e-12)
    assert e[3] == pytest.approx(1 / 9, rel=0.05) and e[4] == 0.0


def test_bow_vocabulary_fit_transform():
    rng = np.random.default_rng(3)
    clouds = [box_surface((0.2, 0.1, 0.05), 3000, rng), sphere_surface(0.08, 3000, rng)]
    voc = FPFHVocabulary(n_words=100, random_state=0).fit(clouds)
    assert voc.centers_.shape == (100, 33)
    h = voc.transform(clouds[0])
    assert h.shape == (100,) and h.sum() == pytest.approx(1.0)
    # a rotated copy uses (nearly) the same words; the sphere uses different ones
    h_rot = voc.transform(clouds[0] @ random_rotation(rng).T)
    h_sph = voc.transform(clouds[1])
    assert np.abs(h - h_rot).sum() < 0.5 * np.abs(h - h_sph).sum()
    again = FPFHVocabulary(n_words=100, random_state=0).fit(clouds)
    np.testing.assert_allclose(again.centers_, voc.centers_)
    with pytest.raises(ValueError, match="fit"):
        FPFHVocabulary().transform(clouds[0])
    with pytest.raises(ValueError, match="n_words"):
        FPFHVocabulary(n_words=100).fit([clouds[0][:30]])


def test_semantic_featurizer_layout():
    rng = np.random.default_rng(4)
    mug = Cloud(sphere_surface(0.04, 1500, rng) + [0, 0, 0.8], np.tile([0.8, 0.1, 0.1], (1500, 1)))
    table_pts = np.c_[rng.uniform(-0.5, 0.5, (4000, 2)), np.full(4000, 0.75)]
    table = Cloud(table_pts, None)
    rack = Cloud(box_surface((0.3, 0.2, 0.1), 3000, rng) + [1, 0, 0.05], np.full((3000, 3), 0.5))
    pairs = [SemanticPair(mug, table), SemanticPair(mug, rack), SemanticPair(rack, table, base_height=0.7)]
    sf = SemanticFeaturizer(random_state=0).fit(pairs)
    X = sf.transform(pairs)
    assert X.shape == (3, 801) == (3, N_SEMANTIC) and np.all(np.isfinite(X))
    assert sf.families == SEMANTIC_FAMILIES
    assert sum(s.stop - s.start for s in SEMANTIC_FAMILIES.values()) == 801
    for name, s in SEMANTIC_FAMILIES.items():
        if name == "height":
            continue
        o, b, prod, mn = X[0, s].reshape(4, -1)
        np.testing.assert_allclose(prod, o * b)
        np.testing.assert_allclose(mn, np.minimum(o, b))
    o, b, _, _ = X[0, SEMANTIC_FAMILIES["color"]].reshape(4, -1)
    assert o.sum() == pytest.approx(2.0) and b.sum() == 0.0  # table has no colours
    assert X[0, 800] == pytest.approx(0.75) and X[2, 800] == 0.7
    np.testing.assert_allclose(X[0, :37], X[1, :37])  # same object, cached descriptors
    assert mug.cache is not None
    np.testing.assert_allclose(sf.transform(pairs[:1])[0], X[0])
    with pytest.raises(ValueError, match="fit"):
        SemanticFeaturizer().transform(pairs)
