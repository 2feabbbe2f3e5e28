"""A hand-built plan over the paper-union example, for the export tests.

The planning stages do not exist yet; :func:`fixture_plan` stands in for their
output so the exports can be tested now and a real plan can replace it later. It
has every kind the exports must carry: a transit in, a straight pass along the left
pipe's zenith, a dwell above the union, a loop around the union's nut whose
orientations turn through 360° (so quaternion signs would jump without care), and a
straight pass along the right pipe.
"""

from __future__ import annotations

import math

import numpy as np

from planner.examples import paper_union
from planner.plan import Plan, Segment, plan_from_dict, plan_to_dict
from sniffpath.conventions import R_world_probe_from_direction, quat_wxyz_from_matrix

Z_AXIS_M = 0.050
"""Height of the paper-union pipes' axis."""
STANDOFF_M = 0.005
V_INSPECT_M_S = 0.020
V_TRANSIT_M_S = 0.100
DWELL_S = 3.0


def fixture_plan() -> Plan:
    """A plan of 5 segments (transit, straight, dwell, loop, straight) over ``paper_union()``."""
    r_pipe = 0.00635 / 2
    top = Z_AXIS_M + r_pipe + STANDOFF_M
    down = quat_wxyz_from_matrix(R_world_probe_from_direction([0.0, 0.0, -1.0]))
    positions: list[np.ndarray] = []
    wxyz: list[np.ndarray] = []
    speeds: list[float] = []
    seg_of: list[int] = []
    comp_of: list[str | None] = []
    feat_of: list[str | None] = []
    segments: list[Segment] = []
    times: list[float] = []

    def add(p: list[float] | np.ndarray, q: np.ndarray, v: float, seg: int, comp: str | None, feat: str | None) -> None:
        p = np.asarray(p, dtype=np.float64)
        if not times:
            times.append(0.0)
        elif v == 0.0:
            times.append(times[-1] + DWELL_S)
        else:
            times.append(times[-1] + float(np.linalg.norm(p - positions[-1])) / v)
        positions.append(p)
        wxyz.append(q)
        speeds.append(v)
        seg_of.append(seg)
        comp_of.append(comp)
        feat_of.append(feat)

    def close(index: int, comp: str | None, feat: str | None, topology: str | None, kind: str, v: float, start: int) -> None:
        stop = len(positions)
        pts = np.asarray(positions[max(start - 1, 0) : stop])
        length = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()) if len(pts) > 1 else 0.0
        t0 = times[start - 1] if start > 0 else 0.0
        segments.append(Segment(index, comp, feat, topology, kind, v, length, times[stop - 1] - t0, start, stop))

    # 0: transit from above the left end down to the start of the pass.
    add([-0.2226, 0.0, 0.150], down, V_TRANSIT_M_S, 0, None, None)
    add([-0.2226, 0.0, top], down, V_TRANSIT_M_S, 0, None, None)
    close(0, None, None, None, "transit", V_TRANSIT_M_S, 0)
    # 1: straight along the left pipe's zenith, toward the union.
    s = len(positions)
    for x in np.linspace(-0.2126, -0.0226, 5):
        add([x, 0.0, top], down, V_INSPECT_M_S, 1, "pipe_left", None)
    close(1, "pipe_left", None, "horizontal_pipe", "straight", V_INSPECT_M_S, s)
    # 2: dwell above the left nut's tube transition.
    s = len(positions)
    add(positions[-1], down, 0.0, 2, "union", "nut_a_tube")
    close(2, "union", "nut_a_tube", "horizontal_fitting", "dwell", 0.0, s)
    # 3: a full loop around the nut (x = -22.6 mm), probe pointing at the axis.
    s = len(positions)
    radius = 0.00714 * 2 / math.sqrt(3) + STANDOFF_M
    for phi in np.linspace(0.0, 2 * math.pi, 13):
        radial = np.array([0.0, math.sin(phi), math.cos(phi)])
        R = R_world_probe_from_direction(-radial, up_hint_world=[1.0, 0.0, 0.0])
        q = quat_wxyz_from_matrix(R)
        add(np.array([-0.0226, radius * radial[1], Z_AXIS_M + radius * radial[2]]), q, V_INSPECT_M_S, 3, "union", "nut_a_tube")
    close(3, "union", "nut_a_tube", "horizontal_fitting", "loop", V_INSPECT_M_S, s)
    # 4: straight along the right pipe, starting above the right nut.
    s = len(positions)
    for x in np.linspace(0.0226, 0.2226, 4):
        add([x, 0.0, top], down, V_INSPECT_M_S, 4, "pipe_right", None)
    close(4, "pipe_right", None, "horizontal_pipe", "straight", V_INSPECT_M_S, s)

    return Plan(
        layout_name="paper validation case 1: two horizontal pipes and a union",
        sensor="XXS-H2",
        min_rate_mln_min=20.0,
        strategy="nearest",
        order=[],
        segments=segments,
        positions_world_m=np.asarray(positions),
        wxyz=np.asarray(wxyz),
        v_m_s=np.asarray(speeds),
        t_s=np.asarray(times),
        segment_of_pose=np.asarray(seg_of, dtype=np.int64),
        component_of_pose=comp_of,
        feature_of_pose=feat_of,
        layout=paper_union(),
    )


def test_fixture_plan_is_consistent() -> None:
    plan = fixture_plan()
    assert plan.n_poses == 2 + 5 + 1 + 13 + 4
    assert [s.kind for s in plan.segments] == ["transit", "straight", "dwell", "loop", "straight"]
    for s in plan.segments:
        assert np.all(plan.segment_of_pose[s.pose_start : s.pose_stop] == s.index)
    assert np.all(np.diff(plan.t_s) > 0)
    dwell = plan.segments[2]
    assert plan.v_m_s[dwell.pose_start] == 0.0
    assert plan.t_s[dwell.pose_start] - plan.t_s[dwell.pose_start - 1] == DWELL_S
    np.testing.assert_allclose(np.linalg.norm(plan.wxyz, axis=1), 1.0)
    # The loop turns the probe all the way round: a raw sign jump exists somewhere.
    dots = np.einsum("ij,ij->i", plan.wxyz[:-1], plan.wxyz[1:])
    assert np.any(dots < 0)


def test_fixture_plan_survives_the_native_format() -> None:
    plan = fixture_plan()
    back = plan_from_dict(plan_to_dict(plan))
    np.testing.assert_allclose(back.positions_world_m, plan.positions_world_m, atol=1e-9)
    assert back.layout == plan.layout


def test_the_plan_file_is_the_native_dict_one_pose_per_line() -> None:
    """plan_to_json writes exactly plan_to_dict's JSON (values and key order), quickly and one pose per line."""
    import json

    from planner.plan import plan_to_json

    plan = fixture_plan()
    plan.component_of_pose[0] = 'odd "id" \\ ü'  # escaped as JSON, not as Python
    text = plan_to_json(plan)
    expected = plan_to_dict(plan)
    assert json.loads(text) == json.loads(json.dumps(expected))
    assert list(json.loads(text)) == list(expected)  # key order
    pose_lines = [line for line in text.splitlines() if line.lstrip().startswith('{"position"')]
    assert len(pose_lines) == plan.n_poses
    assert 'odd \\"id\\" \\\\ ü' in pose_lines[0]
    back = plan_from_dict(json.loads(text))
    np.testing.assert_allclose(back.positions_world_m, plan.positions_world_m, atol=1e-9)
    np.testing.assert_allclose(back.t_s, plan.t_s, atol=1e-9)


def test_the_plan_file_keeps_every_number_exactly_and_spells_non_finite_ones_as_the_encoder_does() -> None:
    """The plan file's numbers come from the arrays in native code: tiny, negative-zero, large and rounded values
    parse back to exactly what plan_to_dict holds; a plan with an infinite speed limit is still written (as the
    standard encoder's Infinity), not silently nulled."""
    import dataclasses
    import json

    from planner.plan import plan_to_json

    plan = fixture_plan()
    plan.positions_world_m[0] = [1e-5, -0.0, 123456.789012345678]
    plan.positions_world_m[1] = [0.1 + 0.2, 2.5e-10, -7.0]
    text = plan_to_json(plan)
    assert json.loads(text) == json.loads(json.dumps(plan_to_dict(plan)))
    assert json.loads(text)["poses"][0]["position"] == [1e-5, 0.0, 123456.789012346]

    plan.segments[0] = dataclasses.replace(plan.segments[0], v_max_m_s=math.inf)
    text = plan_to_json(plan)
    assert '"v_max_m_s": Infinity' in text
    assert json.loads(text) == json.loads(json.dumps(plan_to_dict(plan)))


# --- helpers shared by the export tests -------------------------------------------------


def T_world_probe_of(plan: Plan) -> np.ndarray:
    """The plan's poses as ``(N, 4, 4)`` transforms, built with scipy (independent of our converters)."""
    from scipy.spatial.transform import Rotation

    T = np.tile(np.eye(4), (plan.n_poses, 1, 1))
    T[:, :3, :3] = Rotation.from_quat(plan.wxyz, scalar_first=True).as_matrix()
    T[:, :3, 3] = plan.positions_world_m
    return T


def assert_poses_close(T_expected: np.ndarray, positions: np.ndarray, rotations: np.ndarray) -> None:
    """Positions ``(N, 3)`` and rotation matrices ``(N, 3, 3)`` agree with ``T_expected`` ``(N, 4, 4)``.

    Within ``TOL.pose_position_m`` and ``TOL.pose_angle_rad`` (geodesic angle).
    """
    from scipy.spatial.transform import Rotation

    from sniffpath.conventions import TOL

    assert positions.shape == (len(T_expected), 3)
    pos_err = np.linalg.norm(positions - T_expected[:, :3, 3], axis=1)
    assert pos_err.max(initial=0.0) <= TOL.pose_position_m, f"position off by {pos_err.max():.3g} m"
    rel = Rotation.from_matrix(np.swapaxes(T_expected[:, :3, :3], 1, 2) @ rotations)
    ang_err = rel.magnitude()
    assert ang_err.max(initial=0.0) <= TOL.pose_angle_rad, f"orientation off by {ang_err.max():.3g} rad"


def assert_one_hemisphere(q: np.ndarray) -> None:
    """Consecutive quaternions ``(N, 4)`` (any order) never jump sign."""
    dots = np.einsum("ij,ij->i", q[:-1], q[1:])
    assert np.all(dots >= 0), f"sign jump after pose {int(np.argmin(dots))}"


def rotated_union_plan() -> Plan:
    """The fixture plan over a layout whose union is tilted and rolled, for frame tests."""
    layout = paper_union()
    layout["components"][1]["pose"] = {"position": [10.0, -5.0, 60.0], "axis": [0.6, 0.8, 0.0], "roll_deg": 30.0}
    plan = fixture_plan()
    plan.layout = layout
    return plan
