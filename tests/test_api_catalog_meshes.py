"""Mesh uploads (STL, OBJ, GLB): stored when they load and are watertight, refused with the reason otherwise."""

from __future__ import annotations

import io
from typing import Any

import numpy as np
import pytest
import trimesh

from db.catalog import DatabaseCatalog
from db.engine import Database
from planner.catalog import MeshBody
from tests.db_fixtures import EDITOR, dump_database

UNION = "HyLok CUA-4-STEL"
MEDIA = {"stl": "model/stl", "obj": "model/obj", "glb": "model/gltf-binary"}


def _box_bytes(extents: tuple[float, float, float], file_format: str, open_surface: bool = False) -> bytes:
    mesh = trimesh.creation.box(extents)
    if open_surface:
        mesh = trimesh.Trimesh(mesh.vertices, mesh.faces[:-2])  # two triangles missing: a hole
    data = mesh.export(file_type=file_format)
    return data if isinstance(data, bytes) else data.encode()


def _union(api: Any) -> tuple[str, int]:
    (line,) = api.get("/api/fitting-types", params={"name": UNION}).json()
    return f"/api/fitting-types/{line['id']}", line["version"]


def _upload(api: Any, url: str, version: int, name: str, data: bytes, **form: str) -> Any:
    return api.put(f"{url}/mesh", files={"file": (name, data)}, data={"version": str(version), **form}, headers=EDITOR)


@pytest.mark.parametrize(("file_format", "scale"), [("stl", 1.0), ("obj", 1.0), ("glb", 1e-3)])
def test_a_watertight_mesh_becomes_the_body(catalog_api: Any, seeded_database: Database, file_format: str, scale: float) -> None:
    url, version = _union(catalog_api)
    # The union is 45.2 mm long: a 50 x 20 x 20 mm box holds every sealing circle. GLB is metres by spec.
    data = _box_bytes((50 * scale, 20 * scale, 20 * scale), file_format)
    response = _upload(catalog_api, url, version, f"union.{file_format}", data)
    assert response.status_code == 200, response.text
    body = response.json()["body"]
    assert body["kind"] == "mesh" and body["format"] == file_format
    assert np.allclose(body["bounds"], [[-25, -10, -10], [25, 10, 10]], atol=1e-3)
    assert response.json()["version"] == version + 1

    download = catalog_api.get(body["url"])
    assert download.status_code == 200 and download.headers["content-type"] == MEDIA[file_format]
    stored = trimesh.load(io.BytesIO(download.content), file_type=file_format, force="mesh")
    assert np.allclose(stored.bounds, [[-0.025, -0.01, -0.01], [0.025, 0.01, 0.01]], atol=1e-6)  # metres inside

    union = DatabaseCatalog(seeded_database.read_sessions).fitting_type(UNION)
    assert union is not None and isinstance(union.body, MeshBody) and union.body.data == download.content


def test_a_glb_body_is_checked_and_shown_in_the_z_up_component_frame(catalog_api: Any) -> None:
    """glTF is +Y up: a box 30 mm along glTF's y (its height) is 30 mm along the component's z, where the
    sealing circles are checked against it and the bounds are reported (as the viewer and collision load it)."""
    url, version = _union(catalog_api)
    response = _upload(catalog_api, url, version, "union.glb", _box_bytes((0.05, 0.03, 0.02), "glb"))
    assert response.status_code == 200, response.text
    assert np.allclose(response.json()["body"]["bounds"], [[-25, -10, -15], [25, 10, 15]], atol=1e-3)


@pytest.mark.parametrize(
    ("name", "data", "path", "message"),
    [
        ("open.stl", _box_bytes((50, 20, 20), "stl", open_surface=True), "file", "not watertight"),
        ("noise.stl", b"solid nothing here\n", "file", "no triangles"),
        ("noise.glb", b"glTF but not really", "file", "not a readable GLB file"),
        ("union.step", _box_bytes((50, 20, 20), "stl"), "file", "cannot tell the mesh format"),
        ("small.stl", _box_bytes((10, 10, 10), "stl"), "sealing_features[0].params.centre", "outside the part's bounds"),
    ],
)
def test_a_bad_mesh_is_refused_with_the_reason_and_changes_nothing(
    catalog_api: Any, seeded_database: Database, name: str, data: bytes, path: str, message: str
) -> None:
    url, version = _union(catalog_api)
    before = dump_database(seeded_database)
    response = _upload(catalog_api, url, version, name, data)
    assert response.status_code == 422, response.text
    assert any(p["path"] == path and message in p["message"] for p in response.json()["detail"]), response.json()
    assert dump_database(seeded_database) == before


def test_oversized_uploads_stale_versions_and_viewers_are_refused(make_api_client: Any, seeded_database: Database) -> None:
    api = make_api_client(max_mesh_bytes=1000)
    url, version = _union(api)
    before = dump_database(seeded_database)
    big = _box_bytes((50, 20, 20), "obj") + b"\n" * 1000
    assert _upload(api, url, version, "big.obj", big).status_code == 413
    assert _upload(api, url, version + 1, "u.stl", _box_bytes((50, 20, 20), "stl")).status_code == 409
    viewer = api.put(f"{url}/mesh", files={"file": ("u.stl", b"x")}, data={"version": str(version)})
    assert viewer.status_code == 401
    assert dump_database(seeded_database) == before


def test_deleting_the_mesh_leaves_no_body(catalog_api: Any) -> None:
    url, version = _union(catalog_api)
    assert catalog_api.get(f"{url}/mesh").status_code == 404  # the seed body is parametric
    assert _upload(catalog_api, url, version, "u.stl", _box_bytes((50, 20, 20), "stl")).status_code == 200
    assert catalog_api.delete(f"{url}/mesh", params={"version": version + 1}, headers=EDITOR).status_code == 204
    assert catalog_api.get(url).json()["body"] is None
    assert catalog_api.get(f"{url}/mesh").status_code == 404
