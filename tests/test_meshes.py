"""Component meshes: closed shells whose volume and bounds follow from the geometry."""

from __future__ import annotations

import io
import math

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.catalog import BodySection, FittingType, MeshBody, ParametricBody
from planner.catalog_file import builtin_catalog
from planner.examples import UNION, paper_bend, paper_union
from planner.layout import Attributes
from planner.layout_io import layout_from_data
from planner.meshes import (
    CIRCLE_SEGMENTS,
    R_ZUP_FROM_GLTF,
    fitting_mesh,
    layout_meshes,
    pipe_centreline_length_m,
    pipe_mesh,
)
from planner.model import PipeSpec, resolve_layout

# Area of the regular n-gon inscribed in the unit circle, relative to the circle.
POLYGON_AREA_RATIO = CIRCLE_SEGMENTS / (2 * math.pi) * math.sin(2 * math.pi / CIRCLE_SEGMENTS)


def _pipe(points_m: list[list[float]], od_m: float = 0.00635, bend_m: float | None = None) -> PipeSpec:
    return PipeSpec("p", 0, od_m, np.asarray(points_m, dtype=np.float64), bend_m, Attributes())


def _tube_volume(pipe: PipeSpec) -> float:
    return math.pi * pipe.radius_m**2 * POLYGON_AREA_RATIO * pipe_centreline_length_m(pipe)


def test_straight_pipe_is_a_closed_cylinder_of_the_right_size() -> None:
    pipe = _pipe([[0, 0, 0.05], [0.2, 0, 0.05]])
    mesh = pipe_mesh(pipe)
    assert mesh.is_watertight and mesh.is_volume
    assert mesh.volume == pytest.approx(_tube_volume(pipe), rel=1e-9)
    lo, hi = mesh.bounds
    np.testing.assert_allclose([lo[0], hi[0]], [0.0, 0.2], atol=1e-12)
    np.testing.assert_allclose([lo[2], hi[2]], [0.05 - pipe.radius_m, 0.05 + pipe.radius_m], atol=1e-12)


def test_mitred_corner_keeps_the_volume_of_the_polyline() -> None:
    # Without a bend radius the runs meet in the bisector plane; the wedges cancel.
    pipe = _pipe([[0, 0, 0], [0.1, 0, 0], [0.1, 0, 0.1], [0.2, 0.05, 0.1]])
    mesh = pipe_mesh(pipe)
    assert mesh.is_watertight and mesh.is_volume
    assert mesh.volume == pytest.approx(_tube_volume(pipe), rel=1e-9)


def test_bends_follow_the_bend_radius() -> None:
    layout = resolve_layout(layout_from_data(paper_bend()))
    pipe = next(p for p in layout.pipes if p.id == "pipe_bend")
    assert pipe.bend_radius_m == pytest.approx(0.030)
    mesh = pipe_mesh(pipe)
    assert mesh.is_watertight and mesh.is_volume
    # Chords of the arc shorten the centre line a little; 7.5° steps lose < 0.1 %.
    assert mesh.volume == pytest.approx(_tube_volume(pipe), rel=1e-3)
    # Every vertex lies one tube radius from the rounded centre line: the arc of the
    # first bend has its centre 30 mm inside the corner at (200, 0, 100) mm.
    centre = np.array([0.170, 0.0, 0.130])
    v = mesh.vertices
    in_bend = (v[:, 0] > 0.170 + 1e-9) & (v[:, 2] < 0.130 - 1e-9) & (np.abs(v[:, 1]) <= pipe.radius_m)
    d_plane = np.hypot(v[in_bend, 0] - centre[0], v[in_bend, 2] - centre[2])
    dist_to_arc = np.hypot(d_plane - 0.030, v[in_bend, 1])
    assert in_bend.sum() > 100
    np.testing.assert_allclose(dist_to_arc, pipe.radius_m, atol=1e-9)
    # The rounded corner stays inside the sharp one.
    assert mesh.bounds[1, 0] == pytest.approx(0.400, abs=1e-9)
    assert mesh.bounds[1, 2] == pytest.approx(0.400 + pipe.radius_m, abs=1e-9)


@settings(max_examples=25, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)),
        min_size=2,
        max_size=5,
    )
)
def test_any_mitred_polyline_is_closed_with_the_swept_volume(raw: list[tuple[float, float, float]]) -> None:
    pts = np.cumsum(np.asarray(raw), axis=0)
    seg = np.diff(pts, axis=0)
    length = np.linalg.norm(seg, axis=1)
    if np.any(length < 0.05):
        return
    d = seg / length[:, None]
    if np.any(np.einsum("ij,ij->i", d[:-1], d[1:]) < math.cos(math.radians(100))):
        return  # sharp mitres of a thick tube fold over themselves
    pipe = _pipe(pts.tolist(), od_m=0.01)
    mesh = pipe_mesh(pipe)
    assert mesh.is_watertight
    assert mesh.volume == pytest.approx(_tube_volume(pipe), rel=1e-6)


def test_union_body_is_three_hex_prisms() -> None:
    ftype = builtin_catalog().fitting_type(UNION)
    assert ftype is not None and isinstance(ftype.body, ParametricBody)
    mesh = fitting_mesh(ftype)
    assert mesh.is_watertight and mesh.is_volume
    hex_area = [2 * math.sqrt(3) * s.radius_m**2 for s in ftype.body.sections]
    lengths = [np.linalg.norm(np.subtract(s.end_m, s.start_m)) for s in ftype.body.sections]
    assert mesh.volume == pytest.approx(sum(a * ell for a, ell in zip(hex_area, lengths, strict=True)), rel=1e-9)
    # Flats face local +z: the height is across flats, the width across corners.
    nut = max(s.radius_m for s in ftype.body.sections)
    lo, hi = mesh.bounds
    np.testing.assert_allclose([lo[2], hi[2]], [-nut, nut], atol=1e-12)
    np.testing.assert_allclose([lo[1], hi[1]], [-nut * 2 / math.sqrt(3), nut * 2 / math.sqrt(3)], atol=1e-12)
    np.testing.assert_allclose([lo[0], hi[0]], [-0.0226, 0.0226], atol=1e-12)


def test_cylinder_section_and_bodiless_type() -> None:
    ft = FittingType("c", "other", 0.01, body=ParametricBody((BodySection("cylinder", (0, 0, 0), (0, 0, 0.02), 0.004),)))
    mesh = fitting_mesh(ft)
    assert mesh.is_watertight and mesh.is_volume
    assert mesh.volume == pytest.approx(math.pi * 0.004**2 * POLYGON_AREA_RATIO * 0.02, rel=1e-9)
    bare = fitting_mesh(FittingType("bare", "other", 0.01))
    assert bare.is_watertight and bare.volume > 0


def test_mesh_bodies_load_from_bytes_and_glb_turns_to_z_up() -> None:
    box = trimesh.creation.box(extents=[0.04, 0.02, 0.01])
    stl = box.export(file_type="stl")
    mesh = fitting_mesh(FittingType("m", "other", 0.01, body=MeshBody("stl", stl)))
    assert mesh.is_watertight
    np.testing.assert_allclose(mesh.extents, [0.04, 0.02, 0.01], atol=1e-7)
    # A GLB is +Y up: its 0.01 m extent along +Y is the height, local +z here.
    glb_box = trimesh.creation.box(extents=[0.04, 0.01, 0.02])
    glb = trimesh.Scene(glb_box).export(file_type="glb")
    mesh = fitting_mesh(FittingType("g", "other", 0.01, body=MeshBody("glb", glb)))
    np.testing.assert_allclose(mesh.extents, [0.04, 0.02, 0.01], atol=1e-7)
    np.testing.assert_allclose(R_ZUP_FROM_GLTF @ [0, 1, 0], [0, 0, 1])
    assert io.BytesIO(glb).read(4) == b"glTF"


def test_layout_meshes_place_every_component_in_the_world() -> None:
    layout = resolve_layout(layout_from_data(paper_union()))
    meshes = layout_meshes(layout, builtin_catalog())
    assert list(meshes) == ["pipe_left", "union", "pipe_right"]
    assert all(m.is_watertight for m in meshes.values())
    np.testing.assert_allclose(meshes["union"].centroid, [0.0, 0.0, 0.05], atol=1e-9)
    # The pipes end where the union's nuts end.
    assert meshes["pipe_left"].bounds[1, 0] == pytest.approx(meshes["union"].bounds[0, 0], abs=1e-12)
    assert meshes["pipe_right"].bounds[0, 0] == pytest.approx(meshes["union"].bounds[1, 0], abs=1e-12)


def test_unknown_fitting_type_is_named() -> None:
    data = paper_union()
    data["components"][1]["fitting_type"] = "nope"
    layout = resolve_layout(layout_from_data(data))
    with pytest.raises(KeyError, match="'union': unknown fitting type 'nope'"):
        layout_meshes(layout, builtin_catalog())
