"""Stability features (single 145, multi 178) on hand-built clouds with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from placer_core.features.config import MULTI_CONFIG, SINGLE_CONFIG
from placer_core.features.stability import (
    MULTI_FAMILIES,
    SINGLE_FAMILIES,
    StabilityFeaturizer,
    multi_stability_features,
    single_features,
)

C = SINGLE_FAMILIES["contact"]
G = SINGLE_FAMILIES["caging"]
H = SINGLE_FAMILIES["histogram"]


def box_cloud(size, n_per_face, rng, bottom_at=0.0):
    """Surface samples of an axis-aligned box centred in XY at 0 with its bottom at ``bottom_at``."""
    size = np.asarray(size, dtype=float)
    pts = []
    for ax in range(3):
        for s in (-1.0, 1.0):
            p = rng.uniform(-0.5, 0.5, (n_per_face, 3)) * size
            p[:, ax] = s * size[ax] / 2
            pts.append(p)
    out = np.concatenate(pts)
    out[:, 2] += bottom_at + size[2] / 2
    return out


def plane(half, spacing, z=0.0, rng=None):
    g = np.arange(-half, half + 1e-12, spacing)
    X, Y = np.meshgrid(g, g)
    P = np.c_[X.ravel(), Y.ravel(), np.full(X.size, z)]
    if rng is not None:  # jitter so that no point sits exactly on a bin edge
        P[:, :2] += rng.uniform(-spacing / 4, spacing / 4, (len(P), 2))
    return P


def rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def test_dimensions_and_families():
    assert SINGLE_CONFIG.n_features() == 145 and MULTI_CONFIG.n_features() == 178
    assert [(s.start, s.stop) for s in SINGLE_FAMILIES.values()] == [(0, 12), (12, 49), (49, 145)]
    assert [(s.start, s.stop) for s in MULTI_FAMILIES.values()] == [(0, 12), (12, 16), (16, 178)]


def test_box_on_plane_contacts():
    rng = np.random.default_rng(0)
    obj = box_cloud((0.10, 0.06, 0.04), 200, rng)
    area = plane(0.4, 0.005, rng=rng)
    f = single_features(obj, area)
    assert f.shape == (145,) and np.all(np.isfinite(f))
    c = f[C]
    assert c[0] == pytest.approx(0.0, abs=1e-12)  # falling distance: resting
    assert c[2] == pytest.approx(0.0, abs=1e-12)  # Z variance of a flat support
    assert c[5] == pytest.approx(0.0, abs=1e-12)  # third eigenvalue
    # the whole footprint (grown by the 1 cm column) is the contact set: XY variance of a
    # uniform 12 x 8 cm rectangle = (0.12^2 + 0.08^2) / 12
    assert c[1] == pytest.approx((0.12**2 + 0.08**2) / 12, rel=0.08)
    assert c[3] >= c[4] >= c[5] and c[6] == pytest.approx(c[4] / c[3])
    # centroid inside the hull, 3 cm + 1 cm column from the nearest (long) side
    assert c[8] == pytest.approx(0.04, abs=0.003)
    assert c[9] == pytest.approx(1.0, abs=0.08)
    assert c[10] == 0.0 and c[11] == 1.0  # nothing below the area, everything above


def test_falling_distance_and_offside_com():
    rng = np.random.default_rng(1)
    obj = box_cloud((0.10, 0.06, 0.04), 200, rng, bottom_at=0.05)
    area = plane(0.4, 0.005, rng=rng)
    assert single_features(obj, area)[0] == pytest.approx(0.05, abs=1e-9)
    # a ledge under only the right 3 cm of the box: COM (centroid) outside the contact hull
    ledge = area[area[:, 0] > 0.02]
    c = single_features(box_cloud((0.10, 0.06, 0.04), 200, rng), ledge)[C]
    assert c[0] == pytest.approx(0.0, abs=1e-12)
    assert c[8] == pytest.approx(-0.02, abs=0.004)
    assert 0.2 < c[9] < 0.5


def test_degenerate_inputs_give_fill_values():
    rng = np.random.default_rng(2)
    obj = box_cloud((0.05, 0.05, 0.05), 50, rng)
    for area in (np.zeros((0, 3)), plane(0.1, 0.01, rng=rng) + [1.0, 0, 0], obj[:1] - [0, 0, 1.0]):
        f = single_features(obj, area)
        assert np.all(np.isfinite(f))
        if len(area) == 0 or area[0, 0] > 0.5:
            assert f[0] == SINGLE_CONFIG.no_contact_distance
            assert np.all(f[G][:9] == pytest.approx(-0.6 * 0.025))  # empty regions: space bottom
            assert np.all(f[G][21:] == -1.0)  # empty polar cells
        g = multi_stability_features(obj, area)
        assert g.shape == (178,) and np.all(np.isfinite(g))
    # a single-point object, a flat object and a vertical segment
    for o in (np.zeros((1, 3)), plane(0.02, 0.01), np.c_[np.zeros(5), np.zeros(5), np.linspace(0, 0.1, 5)]):
        assert np.all(np.isfinite(single_features(o, plane(0.2, 0.01, z=-0.001))))
    with pytest.raises(ValueError, match="obj_points"):
        single_features(np.zeros((0, 3)), plane(0.1, 0.01))
    with pytest.raises(ValueError, match="NaN"):
        single_features(np.full((3, 3), np.nan), plane(0.1, 0.01))


def pen_in_holder(rng):
    """A 1 x 1.4 x 15 cm stick standing in a square holder (walls at u = +-6.5 mm, v = +-9 mm, 8 cm)."""
    pen = box_cloud((0.010, 0.014, 0.15), 300, rng)
    walls = []
    for x in (-0.0065, 0.0065):
        w = np.c_[np.full(400, x), rng.uniform(-0.009, 0.009, 400), rng.uniform(0, 0.08, 400)]
        walls.append(w)
    for y in (-0.009, 0.009):
        w = np.c_[rng.uniform(-0.0065, 0.0065, 400), np.full(400, y), rng.uniform(0, 0.08, 400)]
        walls.append(w)
    bottom = np.c_[rng.uniform(-0.005, 0.005, 200), rng.uniform(-0.007, 0.007, 200), np.zeros(200)]
    return pen, np.concatenate(walls + [bottom])


def test_pen_in_holder_caging():
    rng = np.random.default_rng(3)
    pen, holder = pen_in_holder(rng)
    f = single_features(pen, holder)
    g = f[G]
    heights = g[:9].reshape(3, 3)  # regions (e2 index, e3 index); e2 is the pen's long (1.4 cm) axis
    expect = np.full((3, 3), 0.08)
    expect[1, 1] = 0.0  # only the holder's bottom is under the pen
    np.testing.assert_allclose(heights, expect, atol=2e-3)
    d = g[9:21].reshape(3, 4)  # levels bottom/centre/top x [-e2, +e2, -e3, +e3]
    # each slab spans the corners, where the crossing walls reach the centre zone's edge (1.05 a):
    # the nearest wall point is 0.05 a from the pen (a = 7 mm along e2, 5 mm along e3)
    np.testing.assert_allclose(d[1], [0.00035, 0.00035, 0.00025, 0.00025], atol=6e-5)
    a = np.array([0.007, 0.007, 0.005, 0.005])
    np.testing.assert_allclose(d[0], 0.6 * a, atol=2e-4)  # empty levels: the space's outer edge
    np.testing.assert_allclose(d[2], 0.6 * a, atol=2e-4)
    polar = g[21:].reshape(4, 4)
    assert polar.max() == pytest.approx(0.08 / 0.15, abs=0.01)
    assert polar[:, 0].max() == polar.max()  # aligned so the highest cell comes first
    c = f[C]
    assert c[0] == pytest.approx(0.0, abs=1e-3)  # resting on the holder's bottom
    assert 0.0 < c[10] < 1.0  # part of the pen is below the walls' top


def test_histogram_counts_known_grid():
    rng = np.random.default_rng(4)
    # object: 400 points uniform in a 2 cm-radius disc at z in [0, 0.04]; centroid (0, 0)
    r = 0.02 * np.sqrt(rng.uniform(0, 1, 400))
    t = rng.uniform(0, 2 * np.pi, 400)
    obj = np.c_[r * np.cos(t), r * np.sin(t), rng.uniform(0, 0.04, 400)]
    obj[0] = [0.02, 0, 0.0]  # fix rho_max = 2 cm and the height exactly
    obj[1] = [-0.02, 0, 0.04]
    # area: three points per known cell; bins are 0.02/6 m radially and 0.02 m vertically
    dr, dz = 0.02 / 6, 0.02
    cells = {(0, 7): 3, (1, 0): 2, (3, 6): 1}  # (z row, rho ring): count
    pts = []
    for (iz, ir), k in cells.items():
        for j in range(k):
            ang = 0.7 * j + 0.3
            rr = (ir + 0.5) * dr
            pts.append([rr * np.cos(ang), rr * np.sin(ang), -dz + (iz + 0.5) * dz])
    pts.append([0.2, 0.0, 0.01])  # outside the cylinder
    f = single_features(obj, np.array(pts))[H]
    ho, ha, ratio = f[:32].reshape(4, 8), f[32:64].reshape(4, 8), f[64:].reshape(4, 8)
    assert ho.sum() == 400 and ho[0].sum() == 0 and ho[3].sum() == 0 and ho[:, 6:].sum() == 0
    expect = np.zeros((4, 8))
    for (iz, ir), k in cells.items():
        expect[iz, ir] = k
    np.testing.assert_array_equal(ha, expect)
    assert ratio[1, 0] == min(ho[1, 0] / 2, 10.0)
    assert np.all(ratio[ho > 0][ha[ho > 0] == 0] == 10.0) and np.all(ratio[ho == 0] == 0)


def scene(rng):
    """An asymmetric object (tilted box + blob) over a bumpy area with a wall and a post."""
    R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    R *= np.sign(np.linalg.det(R))
    obj = box_cloud((0.08, 0.05, 0.03), 150, rng) @ R.T
    obj = np.concatenate([obj, rng.normal([0.03, 0.01, 0.02], 0.01, (150, 3))])
    obj[:, 2] -= obj[:, 2].min() - 0.003
    area = plane(0.25, 0.006, rng=rng)
    area[:, 2] += 0.004 * np.sin(40 * area[:, 0]) * np.cos(25 * area[:, 1])
    wall = np.c_[rng.uniform(-0.06, 0.06, 800), np.full(800, 0.06), rng.uniform(0, 0.07, 800)]
    post = np.c_[rng.normal([-0.07, -0.02], 0.004, (300, 2)), rng.uniform(0, 0.05, 300)]
    return obj, np.concatenate([area, wall, post])


@pytest.mark.parametrize("seed", [5, 6, 7])
def test_translation_and_z_rotation_invariance(seed):
    rng = np.random.default_rng(seed)
    obj, area = scene(rng)
    f0 = single_features(obj, area)
    m0 = multi_stability_features(obj, area)
    assert np.all(f0[G][:9] > -0.01)  # the scene does cage the object somewhere
    for _ in range(3):
        R, t = rz(rng.uniform(0, 2 * np.pi)), rng.uniform(-2, 2, 3)
        f1 = single_features(obj @ R.T + t, area @ R.T + t)
        np.testing.assert_allclose(f1, f0, rtol=1e-6, atol=1e-8)
        m1 = multi_stability_features(obj @ R.T + t, area @ R.T + t)
        np.testing.assert_allclose(m1, m0, rtol=1e-6, atol=1e-8)


def test_multi_layout():
    rng = np.random.default_rng(8)
    obj = box_cloud((0.10, 0.06, 0.04), 200, rng)
    area = plane(0.4, 0.005, rng=rng)
    m = multi_stability_features(obj, area)
    s = single_features(obj, area)
    np.testing.assert_allclose(m[:12], s[:12])  # same contact features
    np.testing.assert_allclose(m[12:16], 0.0, atol=1e-12)  # flat support around: relative height 0
    ho, hb = m[16:97].reshape(9, 9), m[97:].reshape(9, 9)
    assert ho.sum() == len(obj) and ho[0].sum() == 0 and ho[8].sum() == 0 and ho[:, 7:].sum() == 0
    assert hb[1].sum() > 0 and hb[0].sum() == 0 and hb[2:].sum() == 0  # the plane is in the object's bottom row


def test_batch_matches_single():
    rng = np.random.default_rng(9)
    local = box_cloud((0.10, 0.06, 0.04), 170, rng, bottom_at=-0.02)  # ~1000 points
    area = plane(0.35, 0.005, rng=rng)  # ~20k points
    poses = np.tile(np.eye(4), (60, 1, 1))
    for T in poses:
        T[:3, :3] = rz(rng.uniform(0, 2 * np.pi))
        T[:3, 3] = [rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), 0.02]
    fz = StabilityFeaturizer(area)
    F = fz.batch(local, poses)  # (its speed is measured by `polar bench features`, not asserted here)
    assert F.shape == (60, 145)
    T = poses[7]
    np.testing.assert_allclose(F[7], single_features(local @ T[:3, :3].T + T[:3, 3], area))
    np.testing.assert_allclose(F[:, 0], 0.0, atol=1e-9)
