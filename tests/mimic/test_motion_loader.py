"""mimic.motion: the loader's semantics on every shipped clip and its errors on bad files."""

import json

import numpy as np
import pytest

from mimic import quat
from mimic.motion import MotionFormatError, load_motion, motion_path, shipped_motions

# frames, duration (s), loop: the clip table of motions/README.md
SPEC_TABLE = {
    "backflip": (29, 1.75, "wrap"),
    "cartwheel": (164, 2.7166, "wrap"),
    "crawl": (177, 2.9332, "wrap"),
    "dance_b": (153, 2.5332, "wrap"),
    "getup_facedown": (183, 3.0332, "none"),
    "jog": (26, 0.8333, "wrap"),
    "jump": (107, 1.7666, "wrap"),
    "kick": (47, 1.5333, "none"),
    "punch": (65, 2.1333, "none"),
    "roll": (121, 2.0159, "wrap"),
    "run": (25, 0.8000, "wrap"),
    "spin": (107, 4.4167, "wrap"),
    "spinkick": (78, 1.2833, "wrap"),
    "walk": (39, 1.2666, "wrap"),
}
QUAT_SLOTS = [3, 7, 11, 15, 20, 24, 29, 34, 38]
ALL_CLIPS = sorted(shipped_motions())


def raw_frames(name):
    return np.array(json.loads(motion_path(name).read_text())["Frames"], dtype=float)


def test_every_spec_clip_is_shipped():
    assert set(ALL_CLIPS) == set(SPEC_TABLE)


@pytest.mark.parametrize("name", ALL_CLIPS)
def test_shipped_clip_facts(name):
    m = load_motion(motion_path(name))
    frames, duration, loop = SPEC_TABLE[name]
    assert m.num_frames == frames
    assert m.duration == pytest.approx(duration, abs=1e-4)
    assert m.loop == loop
    assert m.poses.shape == (frames, 43)
    # first frame's root x, z at the origin; height kept
    raw = raw_frames(name)
    assert m.poses[0, [0, 2]] == pytest.approx([0.0, 0.0])
    assert m.poses[0, 1] == pytest.approx(raw[0, 2])
    assert np.allclose(m.poses[:, [0, 2]], raw[:, [1, 3]] - raw[0, [1, 3]])
    for s in QUAT_SLOTS:
        assert np.allclose(np.linalg.norm(m.poses[:, s : s + 4], axis=1), 1.0)


@pytest.mark.parametrize("name", ALL_CLIPS)
def test_sampling_at_frame_times_returns_the_frames(name):
    m = load_motion(motion_path(name))
    got = m.sample_pose(m.frame_times[:-1])
    assert np.allclose(got, m.poses[:-1], atol=1e-9)
    if not m.is_cyclic:
        assert np.allclose(m.sample_pose(m.duration), m.poses[-1])


def test_interpolation_lerps_positions_and_slerps_rotations():
    m = load_motion(motion_path("spinkick"))
    i = 10
    t0, t1 = m.frame_times[i], m.frame_times[i + 1]
    mid = m.sample_pose(0.5 * (t0 + t1))
    p0, p1 = m.poses[i], m.poses[i + 1]
    assert mid[:3] == pytest.approx(0.5 * (p0[:3] + p1[:3]))
    assert mid[19] == pytest.approx(0.5 * (p0[19] + p1[19]))  # right knee angle
    for s in QUAT_SLOTS:
        a, b = p0[s : s + 4], p1[s : s + 4]
        b = b if a @ b >= 0 else -b
        halfway = (a + b) / np.linalg.norm(a + b)  # slerp at 1/2 bisects the arc
        assert mid[s : s + 4] == pytest.approx(halfway, abs=1e-9)
    # a quarter of the way: the rotation angle from p0 is a quarter of the whole
    q = m.sample_pose(t0 + 0.25 * (t1 - t0))[7:11]
    whole = quat.angle(quat.multiply(quat.conjugate(p0[7:11]), p1[7:11]))
    part = quat.angle(quat.multiply(quat.conjugate(p0[7:11]), q))
    assert part == pytest.approx(0.25 * whole, rel=1e-6)


@pytest.mark.parametrize("name", [n for n in ALL_CLIPS if SPEC_TABLE[n][2] == "wrap"])
def test_wrap_clips_loop_with_the_cycle_offset(name):
    m = load_motion(motion_path(name))
    # off the cycle boundary, where a clip whose last frame differs from its first jumps
    t = np.linspace(0.0, m.duration, 37, endpoint=False) + 1e-3
    base = m.sample_pose(t)
    offset = m.poses[-1, :3] - m.poses[0, :3]
    offset[1] = 0.0
    for cycles in (1, 3, -1):
        shifted = m.sample_pose(t + cycles * m.duration)
        assert np.allclose(shifted[:, :3], base[:, :3] + cycles * offset, atol=1e-9)
        assert np.allclose(shifted[:, 3:], base[:, 3:], atol=1e-9)  # heading not accumulated
    assert np.allclose(m.sample_velocity(t + 2 * m.duration), m.sample_velocity(t))


def test_walk_root_advances_per_cycle():
    m = load_motion(motion_path("walk"))
    assert m.cycle_offset[0] == pytest.approx(1.239, abs=1e-3)
    assert m.cycle_offset[1] == 0.0


@pytest.mark.parametrize("name", [n for n in ALL_CLIPS if SPEC_TABLE[n][2] == "none"])
def test_acyclic_clips_clamp(name):
    m = load_motion(motion_path(name))
    assert np.allclose(m.sample_pose(-1.0), m.poses[0])
    assert np.allclose(m.sample_pose(m.duration + 5.0), m.poses[-1])
    assert np.all(m.sample_velocity(m.duration + 0.5) == 0.0)
    assert np.all(m.sample_velocity(m.duration) == 0.0)
    assert np.any(m.sample_velocity(0.5 * m.duration) != 0.0)


@pytest.mark.parametrize("name", ALL_CLIPS)
def test_velocities_are_the_finite_differences_of_the_frames(name):
    m = load_motion(motion_path(name))
    for i in range(0, m.num_frames - 1, max(1, m.num_frames // 7)):
        dt = m.frame_times[i + 1] - m.frame_times[i]
        v = m.sample_velocity(m.frame_times[i])
        p0, p1 = m.poses[i], m.poses[i + 1]
        assert v[:3] == pytest.approx((p1[:3] - p0[:3]) / dt)
        # root: world angular velocity, exp(ω dt)·q0 = q1
        q_root = quat.multiply(quat.from_axis_angle(v[3:6] * dt), p0[3:7])
        assert abs(q_root @ p1[3:7]) == pytest.approx(1.0, abs=1e-9)
        # joints: local angular velocity, q0·exp(ω dt) = q1 (pose slot s -> velocity slot s)
        for s in QUAT_SLOTS[1:]:
            q = quat.multiply(p0[s : s + 4], quat.from_axis_angle(v[s : s + 3] * dt))
            assert abs(q @ p1[s : s + 4]) == pytest.approx(1.0, abs=1e-9)
            assert v[s + 3] == 0.0  # the pad slot
        for s in (19, 28, 33, 42):  # knees, elbows
            assert v[s] == pytest.approx((p1[s] - p0[s]) / dt)
        assert v[6] == 0.0


def test_velocity_interpolates_between_frames():
    m = load_motion(motion_path("run"))
    i = 5
    t0, t1 = m.frame_times[i], m.frame_times[i + 1]
    v0, v1 = m.sample_velocity(t0), m.sample_velocity(t1)
    assert m.sample_velocity(0.75 * t0 + 0.25 * t1) == pytest.approx(0.75 * v0 + 0.25 * v1)


def test_last_frame_velocity_copies_the_previous_frame():
    m = load_motion(motion_path("kick"))
    assert np.array_equal(m.frame_velocities[-1], m.frame_velocities[-2])


def test_vectorised_sampling_matches_scalar():
    m = load_motion(motion_path("walk"))
    times = np.array([0.0, 0.31, 1.9, 7.25])
    batch = m.sample_pose(times)
    assert batch.shape == (4, 43)
    for k, t in enumerate(times):
        assert np.allclose(batch[k], m.sample_pose(t))


# -- bad files -------------------------------------------------------------------------------


def good_doc():
    return {"Loop": "wrap", "Frames": raw_frames("walk")[:5].tolist()}


def write(tmp_path, content, name="clip.txt"):
    path = tmp_path / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content if isinstance(content, str) else json.dumps(content))
    return path


def expect_error(path, *fragments):
    with pytest.raises(MotionFormatError) as info:
        load_motion(path)
    message = str(info.value)
    assert str(path) in message
    for fragment in fragments:
        assert fragment in message, message
    return message


def test_good_doc_loads(tmp_path):
    assert load_motion(write(tmp_path, good_doc())).num_frames == 5


def test_not_json(tmp_path):
    expect_error(write(tmp_path, '{"Loop": "wrap", "Frames": [[1, 2'), "not JSON")


def test_not_an_object(tmp_path):
    expect_error(write(tmp_path, [[1, 2, 3]]), "JSON object")


@pytest.mark.parametrize("key", ["Loop", "Frames"])
def test_missing_key(tmp_path, key):
    doc = good_doc()
    del doc[key]
    expect_error(write(tmp_path, doc), "missing key", key)


def test_unknown_loop(tmp_path):
    doc = good_doc() | {"Loop": "pingpong"}
    expect_error(write(tmp_path, doc), "Loop", "pingpong")


def test_frame_of_wrong_length(tmp_path):
    doc = good_doc()
    doc["Frames"][3] = doc["Frames"][3][:40]
    expect_error(write(tmp_path, doc), "frame 3", "expected 44 numbers", "got 40")


def test_frame_not_a_list(tmp_path):
    doc = good_doc()
    doc["Frames"][2] = "oops"
    expect_error(write(tmp_path, doc), "frame 2", "expected 44 numbers")


def test_non_number(tmp_path):
    doc = good_doc()
    doc["Frames"][1][7] = "0.5"
    expect_error(write(tmp_path, doc), "frame 1, value 7", "expected a number")


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity"])
def test_non_finite(tmp_path, literal):
    doc = good_doc()
    text = json.dumps(doc).replace(str(doc["Frames"][2][5]), literal, 1)
    expect_error(write(tmp_path, text), "frame 2, value 5", "non-finite")


@pytest.mark.parametrize("duration", [0.0, -0.03])
def test_non_positive_duration(tmp_path, duration):
    doc = good_doc()
    doc["Frames"][1][0] = duration
    expect_error(write(tmp_path, doc), "frame 1", "duration must be positive")


@pytest.mark.parametrize("duration", [3600.0, 1e15, 1e308])
def test_frame_duration_is_bounded(tmp_path, duration):
    doc = good_doc()
    doc["Frames"][1][0] = duration
    expect_error(write(tmp_path, doc), "frame 1", "duration must be at most 10.0 s")


def test_total_duration_is_bounded(tmp_path):
    doc = good_doc()
    doc["Frames"] = [list(doc["Frames"][0]) for _ in range(100)]
    for row in doc["Frames"]:
        row[0] = 9.0  # each frame within its bound, 891 s in all
    expect_error(write(tmp_path, doc), "add up to 891 s", "at most 600.0 s")


def test_deeply_nested_json(tmp_path):
    expect_error(write(tmp_path, "[" * 100_000 + "]" * 100_000), "nested too deeply")


def test_last_frame_duration_is_ignored(tmp_path):
    doc = good_doc()
    doc["Frames"][-1][0] = 0.0
    assert load_motion(write(tmp_path, doc)).num_frames == 5


def test_zero_norm_quaternion(tmp_path):
    doc = good_doc()
    doc["Frames"][4][12:16] = [0.0, 0.0, 0.0, 0.0]  # neck
    expect_error(write(tmp_path, doc), "frame 4", "values 12-15", "zero-norm quaternion")


@pytest.mark.parametrize("count", [0, 1])
def test_fewer_than_two_frames(tmp_path, count):
    doc = good_doc()
    doc["Frames"] = doc["Frames"][:count]
    expect_error(write(tmp_path, doc), "at least 2 frames")


def test_frames_not_a_list(tmp_path):
    expect_error(write(tmp_path, {"Loop": "none", "Frames": {"0": []}}), "'Frames' must be a list")


def test_missing_file(tmp_path):
    expect_error(tmp_path / "absent.txt", "cannot read")


def test_binary_file(tmp_path):
    expect_error(write(tmp_path, b"\xff\xfe\x00\x81garbage"), "cannot read")


def test_directory_instead_of_file(tmp_path):
    expect_error(tmp_path, "cannot read")
