import numpy as np
import pytest

from placer_core import geometry as g


def test_axis_aligned_rotations_are_24_distinct_proper_rotations():
    Rs = g.axis_aligned_rotations()
    assert len(Rs) == 24
    assert len({R.tobytes() for R in Rs}) == 24
    for R in Rs:
        assert np.allclose(R @ R.T, np.eye(3))
        assert np.isclose(np.linalg.det(R), 1.0)


def test_quaternion_round_trip_and_transform_inverse():
    rng = np.random.default_rng(0)
    for _ in range(20):
        R = g.random_rotation(rng)
        assert np.allclose(g.quat_to_matrix(g.matrix_to_quat(R)), R, atol=1e-10)
        T = g.transform_from(R, rng.normal(size=3))
        assert np.allclose(g.invert_transform(T), np.linalg.inv(T))
        P = rng.normal(size=(5, 3))
        assert np.allclose(g.transform_points(g.invert_transform(T), g.transform_points(T, P)), P)


def test_check_transform_rejects_bad_input():
    with pytest.raises(ValueError, match=r"expected shape \(4, 4\)"):
        g.check_transform(np.eye(3))
    bad = np.eye(4)
    bad[0, 3] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        g.check_transform(bad)
    with pytest.raises(ValueError, match="orthonormal"):
        g.check_transform(np.diag([2.0, 1, 1, 1]))
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        g.check_points(np.zeros((4, 2)))


def test_axis_angle_to_up():
    assert g.axis_angle_to_up(np.eye(3)) == pytest.approx(0.0)
    assert g.axis_angle_to_up(g.rot_x(np.pi / 2)) == pytest.approx(90.0)
    assert g.axis_angle_to_up(g.rot_x(np.pi)) == pytest.approx(180.0)


def test_yaw_of_reads_the_heading_of_a_rotation_or_pose():
    for a in (-3.0, -1.2, 0.0, 0.7, 3.1):
        assert np.isclose(g.yaw_of(g.rot_z(a)), a)
        # a tilt about the object's own x keeps its heading; a pose's rotation part is read
        assert np.isclose(g.yaw_of(g.transform_from(g.rot_z(a) @ g.rot_x(0.4), (1.0, 2.0, 3.0))), a)
    with pytest.raises(ValueError, match=r"\(3, 3\) rotation or \(4, 4\) pose"):
        g.yaw_of(np.eye(2))
