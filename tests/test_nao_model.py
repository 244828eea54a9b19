import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from nao_guide.core import nao_model as nm
from nao_guide.core.kinematics.trajectory import plan


def test_right_arm_mirrors_left_limits():
    for joint in nm.ARM_JOINTS:
        left, right = nm.JOINTS["L" + joint], nm.JOINTS["R" + joint]
        if joint in ("ShoulderRoll", "ElbowRoll"):
            assert (right.lower, right.upper) == (-left.upper, -left.lower)
        else:
            assert (right.lower, right.upper) == (left.lower, left.upper)
        assert right.max_speed == left.max_speed


def test_intrinsics_give_the_datasheet_field_of_view():
    K = nm.nominal_intrinsics()
    assert np.degrees(2 * np.arctan(320 / K[0, 0])) == pytest.approx(60.9)
    assert np.degrees(2 * np.arctan(240 / K[1, 1])) == pytest.approx(47.6)


@given(st.lists(st.floats(-10, 10), min_size=5, max_size=5), st.floats(0.0, 2.0))
def test_safe_command_clamps_and_respects_speed(angles, duration):
    names = nm.arm_joint_names(nm.Side.RIGHT)
    start = np.zeros(5)
    goal, t = nm.safe_command(names, start, np.array(angles), duration)
    for n, g in zip(names, goal, strict=True):
        assert nm.JOINTS[n].lower <= g <= nm.JOINTS[n].upper
    assert t >= duration
    speeds = np.abs(goal - start) / max(t, 1e-12)
    assert np.all(speeds <= np.array([nm.JOINTS[n].max_speed for n in names]) + 1e-9)


def test_unknown_joint_is_refused():
    with pytest.raises(ValueError, match="unknown joint"):
        nm.safe_command(["LKnee"], np.zeros(1), np.zeros(1), 1.0)


@given(st.lists(st.floats(-3, 3), min_size=2, max_size=2), st.floats(0.001, 0.5))
def test_trajectories_never_exceed_speed_or_limits(goal, t):
    names = ["LWristYaw", "LElbowRoll"]
    traj = plan(names, np.array([0.0, -0.5]), [t, 2 * t], [goal, [0.0, -0.5]])
    assert traj.max_speed_ratio() <= 1.0 + 1e-6
    for s in np.linspace(0, traj.duration, 50):
        q = traj.sample(s)
        assert nm.JOINTS["LWristYaw"].lower - 1e-9 <= q[0] <= nm.JOINTS["LWristYaw"].upper + 1e-9
        assert nm.JOINTS["LElbowRoll"].lower - 1e-9 <= q[1] <= nm.JOINTS["LElbowRoll"].upper + 1e-9


def test_quaternion_of_a_rotation_is_mujocos() -> None:
    import mujoco

    from nao_guide.core.frames import quaternion_wxyz, rot_x, rot_y, rot_z

    for R in (np.eye(3), rot_z(0.7), rot_x(-2.9) @ rot_y(1.1) @ rot_z(3.0), rot_y(np.pi)):
        want = np.zeros(4)
        mujoco.mju_mat2Quat(want, np.ascontiguousarray(R).reshape(-1))
        got = quaternion_wxyz(R)
        assert abs(np.linalg.norm(got) - 1.0) < 1e-12
        np.testing.assert_allclose(got * np.sign(got @ want), want, atol=1e-12)


@given(st.lists(st.floats(-2, 2), min_size=2, max_size=2), st.floats(0.001, 0.5),
       st.lists(st.floats(-0.1, 1.2), min_size=1, max_size=20))
def test_sampling_many_times_at_once_is_sampling_each(goal, t, shares):
    traj = plan(["LWristYaw", "LElbowRoll"], np.array([0.0, -0.5]), [t, 2 * t], [goal, [0.0, -0.5]])
    times = np.array(shares) * traj.duration
    q, v = traj.sample_many(times)
    for k, s in enumerate(times):
        q1, v1 = traj.sample_with_velocity(float(s))
        assert q[k] == pytest.approx(q1, abs=1e-12)
        assert v[k] == pytest.approx(v1, abs=1e-9)
