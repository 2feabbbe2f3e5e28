"""Triangle meshes of the components: pipes swept along their axis, fittings from their bodies.

Used by the glTF export and the 3D viewer. Every mesh is in metres.

- :func:`pipe_mesh` sweeps a solid tube of the pipe's outer diameter along its axis
  polyline (world frame). Where the pipe has a ``bend_radius`` the corners are
  rounded by circular arcs of that centre-line radius; without one the corners are
  mitred (the two cylinders meet in the bisector plane). The ring frame is carried
  along by parallel transport, so the tube never twists.
- :func:`fitting_mesh` builds a fitting type's body in its component frame:
  parametric sections are closed cylinders and hexagonal prisms between their start
  and end points; mesh bodies are loaded from their bytes.
- :func:`layout_meshes` places all of them in the world frame.
- :func:`mesh_body_mesh` reads uploaded mesh bytes (a GLB is +Y up and is turned
  to +Z up).

The meshes are closed (watertight) shells. A parametric body is the concatenation of
its sections' shells, not their boolean union: sections that overlap (an elbow's
two arms at the centre) overlap in the mesh too, which renders and collides
correctly but counts the overlap twice in ``volume``.
"""

from __future__ import annotations

import io
import math

import numpy as np
import trimesh

from planner.catalog import BodySection, FeatureCatalog, FittingType, MeshBody, ParametricBody
from planner.model import FittingSpec, Layout, PipeSpec
from sniffpath.conventions import TOL, FloatArray, any_perpendicular, transform_points

CIRCLE_SEGMENTS = 32
"""Vertices around a round cross-section (pipes and cylinder sections)."""
ARC_STEP_RAD = math.radians(7.5)
"""Largest turn between two rings of a bend."""

R_ZUP_FROM_GLTF = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
"""Rotation ``(3, 3)`` from glTF's +Y-up axes to SniffPath's +Z-up axes (+90° about x)."""


# --- pipes ---------------------------------------------------------------------------


def _rotation_between(a: FloatArray, b: FloatArray) -> FloatArray:
    """The smallest rotation ``(3, 3)`` taking unit vector ``a`` to unit vector ``b`` (Rodrigues)."""
    v = np.cross(a, b)
    c = float(np.dot(a, b))
    s = float(np.linalg.norm(v))
    if s < 1e-12:
        if c > 0:
            return np.eye(3)
        # Exactly opposite: any half turn about a perpendicular; layouts refuse
        # polylines that double back, so this is only a guard.
        k = any_perpendicular(a)
        return 2.0 * np.outer(k, k) - np.eye(3)
    k = v / s
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    angle = math.atan2(s, c)
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


def _pipe_rings(pipe: PipeSpec, n_around: int) -> list[FloatArray]:
    """Cross-section rings along the pipe, each ``(n_around, 3)`` in the world frame, from start to end."""
    pts = np.asarray(pipe.axis_world_m, dtype=np.float64)
    r_tube = pipe.radius_m
    seg = np.diff(pts, axis=0)
    dirs = seg / np.linalg.norm(seg, axis=1, keepdims=True)
    phi = np.linspace(0.0, 2.0 * np.pi, n_around, endpoint=False)
    cos_phi, sin_phi = np.cos(phi)[:, None], np.sin(phi)[:, None]

    # (a, b) span the cross-section, perpendicular to the current tangent.
    a = any_perpendicular(dirs[0])
    b = np.cross(dirs[0], a)

    def ring(centre: FloatArray, a_: FloatArray, b_: FloatArray) -> FloatArray:
        return centre + r_tube * (cos_phi * a_ + sin_phi * b_)

    rings = [ring(pts[0], a, b)]
    for j in range(1, len(pts) - 1):
        u_in, u_out = dirs[j - 1], dirs[j]
        turn = math.acos(max(-1.0, min(1.0, float(np.dot(u_in, u_out)))))
        if turn < 1e-9:
            continue  # collinear point: the straight run just goes on
        if pipe.bend_radius_m is None:
            # Mitre: the incoming cylinder's ring, slid along u_in onto the bisector plane.
            m = u_in + u_out
            m /= np.linalg.norm(m)
            q = ring(pts[j], a, b)
            t = -((q - pts[j]) @ m) / float(np.dot(u_in, m))
            rings.append(q + t[:, None] * u_in)
            R = _rotation_between(u_in, u_out)
            a, b = R @ a, R @ b
            continue
        # Arc of centre-line radius r_bend tangent to both runs.
        r_bend = pipe.bend_radius_m
        d = r_bend * math.tan(turn / 2.0)
        p_start = pts[j] - d * u_in
        k = np.cross(u_in, u_out)
        k /= np.linalg.norm(k)
        to_centre = np.cross(k, u_in)  # in the bend plane, perpendicular to u_in, toward the inside
        centre = p_start + r_bend * to_centre
        n_steps = max(2, math.ceil(turn / ARC_STEP_RAD))
        for s in range(n_steps + 1):
            angle = turn * s / n_steps
            R = _rotation_between(u_in, u_out) if s == n_steps else _axis_angle(k, angle)
            c_s = centre + R @ (p_start - centre)
            new = ring(c_s, R @ a, R @ b)
            # Bends that meet with no straight run between start where the last ended.
            if s > 0 or float(np.abs(new - rings[-1]).max()) > TOL.length_m:
                rings.append(new)
        R = _rotation_between(u_in, u_out)
        a, b = R @ a, R @ b
    rings.append(ring(pts[-1], a, b))
    return rings


def _axis_angle(k: FloatArray, angle: float) -> FloatArray:
    """Rotation ``(3, 3)`` by ``angle`` (rad) about the unit axis ``k``."""
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


def _loft(rings: list[FloatArray], start_centre: FloatArray, end_centre: FloatArray) -> trimesh.Trimesh:
    """A closed shell through ``rings`` (each ``(n, 3)``, same n) capped by fans at both ends.

    Rings must turn right-handed about the travel direction (``centre + r(cos φ a +
    sin φ b)`` with ``a × b`` along travel); the faces then wind outward, since the
    side face normal is ``φ̂ × t``, the outward radial direction.
    """
    n = rings[0].shape[0]
    verts = np.concatenate([*rings, start_centre[None, :], end_centre[None, :]], axis=0)
    n_rings = len(rings)
    i_start, i_end = n_rings * n, n_rings * n + 1
    faces: list[list[int]] = []
    for r in range(n_rings - 1):
        for k in range(n):
            a0, a1 = r * n + k, r * n + (k + 1) % n
            b0, b1 = a0 + n, a1 + n
            faces += [[a0, a1, b1], [a0, b1, b0]]
    last = (n_rings - 1) * n
    for k in range(n):
        faces.append([i_start, (k + 1) % n, k])
        faces.append([i_end, last + k, last + (k + 1) % n])
    return trimesh.Trimesh(vertices=verts, faces=np.asarray(faces, dtype=np.int64), process=False)


def pipe_mesh(pipe: PipeSpec, n_around: int = CIRCLE_SEGMENTS) -> trimesh.Trimesh:
    """A closed solid tube of ``pipe.outer_diameter_m`` along ``pipe.axis_world_m`` (world frame, metres).

    Bends follow ``pipe.bend_radius_m`` where given (arcs of at most
    :data:`ARC_STEP_RAD` per ring), otherwise the corners are mitred.
    """
    rings = _pipe_rings(pipe, n_around)
    pts = np.asarray(pipe.axis_world_m, dtype=np.float64)
    return _loft(rings, pts[0], pts[-1])


def pipe_centreline_length_m(pipe: PipeSpec) -> float:
    """Length of the tube's centre line: the polyline, with each rounded corner replaced by its arc."""
    pts = np.asarray(pipe.axis_world_m, dtype=np.float64)
    seg = np.diff(pts, axis=0)
    lengths = np.linalg.norm(seg, axis=1)
    total = float(lengths.sum())
    if pipe.bend_radius_m is None:
        return total
    dirs = seg / lengths[:, None]
    for j in range(1, len(pts) - 1):
        turn = math.acos(max(-1.0, min(1.0, float(np.dot(dirs[j - 1], dirs[j])))))
        d = pipe.bend_radius_m * math.tan(turn / 2.0)
        total += pipe.bend_radius_m * turn - 2.0 * d
    return total


# --- fittings ------------------------------------------------------------------------


def _section_mesh(section: BodySection) -> trimesh.Trimesh:
    """One closed prism between ``start_m`` and ``end_m`` (component frame).

    A hex has ``radius_m`` as half the width across flats; one pair of flats faces the
    component's local +z (or +x for a section along z), so a fitting lying on its
    axis shows a flat to a probe coming from above, as on a real nut.
    """
    start = np.asarray(section.start_m, dtype=np.float64)
    end = np.asarray(section.end_m, dtype=np.float64)
    length = float(np.linalg.norm(end - start))
    if length < TOL.length_m:
        raise ValueError(f"body section from {section.start_m} to {section.end_m} has zero length")
    axis = (end - start) / length
    up = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    a = up - np.dot(up, axis) * axis
    a /= np.linalg.norm(a)
    b = np.cross(axis, a)
    if section.shape == "hex":
        n = 6
        circumradius = section.radius_m * 2.0 / math.sqrt(3.0)
        phase = math.pi / 6.0  # vertices at ±30° from a: the flat between them faces a
    elif section.shape == "cylinder":
        n = CIRCLE_SEGMENTS
        circumradius = section.radius_m
        phase = 0.0
    else:
        raise ValueError(f"unknown body section shape {section.shape!r}; known: cylinder, hex")
    phi = phase + np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    offsets = circumradius * (np.cos(phi)[:, None] * a + np.sin(phi)[:, None] * b)
    return _loft([start + offsets, end + offsets], start, end)


def mesh_body_mesh(body: MeshBody) -> trimesh.Trimesh:
    """An uploaded body as a mesh in the component frame (metres).

    STL and OBJ coordinates are taken as they are. A GLB is glTF, whose spec fixes +Y
    up, so it is turned by :data:`R_ZUP_FROM_GLTF` into SniffPath's +Z-up component
    frame (the inverse of what the glTF export does): a body modelled Z-up with its
    axis along x and exported to GLB by a conforming tool comes back as modelled.
    Anything else that reads stored mesh bytes (bounds, collision) should use this.
    """
    loaded = trimesh.load(io.BytesIO(body.data), file_type=body.file_format, force="mesh")  # process: STL repeats every vertex
    if not isinstance(loaded, trimesh.Trimesh):
        raise ValueError(f"mesh body ({body.file_format}) holds no triangles")
    return in_component_frame(loaded.copy(), body.file_format)


def in_component_frame(mesh: trimesh.Trimesh, file_format: str) -> trimesh.Trimesh:
    """A loaded mesh file turned into the component frame, in place: a GLB by :data:`R_ZUP_FROM_GLTF`, others as they are."""
    if file_format == "glb":
        T = np.eye(4)
        T[:3, :3] = R_ZUP_FROM_GLTF
        mesh.apply_transform(T)
    return mesh


def fitting_mesh(fitting_type: FittingType) -> trimesh.Trimesh:
    """The body of a fitting type in its component frame (metres, main axis local +x).

    Parametric sections become closed cylinders or hex prisms (concatenated, see the
    module notes); a mesh body is loaded from its bytes. A type without a body gets a
    plain cylinder of its tube diameter, one diameter long, so it is still visible.
    """
    body = fitting_type.body
    if isinstance(body, MeshBody):
        return mesh_body_mesh(body)
    if isinstance(body, ParametricBody):
        sections = body.sections
    else:
        half = fitting_type.tube_od_m
        sections = (BodySection("cylinder", (-half / 2, 0.0, 0.0), (half / 2, 0.0, 0.0), half / 2),)
    parts = [_section_mesh(s) for s in sections]
    mesh = trimesh.util.concatenate(parts)
    assert isinstance(mesh, trimesh.Trimesh)
    return mesh


def fitting_instance_mesh(fitting: FittingSpec, catalog: FeatureCatalog) -> trimesh.Trimesh:
    """The fitting's body placed at ``fitting.T_world_component`` (world frame)."""
    ftype = catalog.fitting_type(fitting.fitting_type)
    if ftype is None:
        raise KeyError(f"fitting {fitting.id!r}: unknown fitting type {fitting.fitting_type!r}")
    mesh = fitting_mesh(ftype)
    mesh.apply_transform(fitting.T_world_component)
    return mesh


def layout_meshes(layout: Layout, catalog: FeatureCatalog) -> dict[str, trimesh.Trimesh]:
    """Every component's mesh in the world frame, keyed by component id, in layout order."""
    out: dict[str, trimesh.Trimesh] = {}
    by_type: dict[str, trimesh.Trimesh] = {}  # a plant repeats a few types thousands of times
    for c in layout.components:
        if isinstance(c, PipeSpec):
            out[c.id] = pipe_mesh(c)
            continue
        if c.fitting_type not in by_type:
            ftype = catalog.fitting_type(c.fitting_type)
            if ftype is None:
                raise KeyError(f"fitting {c.id!r}: unknown fitting type {c.fitting_type!r}")
            by_type[c.fitting_type] = fitting_mesh(ftype)
        local = by_type[c.fitting_type]
        out[c.id] = trimesh.Trimesh(
            vertices=transform_points(c.T_world_component, local.vertices), faces=local.faces.copy(), process=False
        )
    return out
