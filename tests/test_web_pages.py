"""The pages and the API docs are served by the app itself and load nothing from another host."""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import Any

EXTERNAL = re.compile(r"""(?:src|href)\s*=\s*["'](?:https?:)?//""", re.IGNORECASE)


def test_docs_and_pages_reference_no_external_host(make_api_client: Callable[..., Any]) -> None:
    client = make_api_client()
    for path in ("/docs", "/redoc", "/", "/editor"):
        r = client.get(path)
        assert r.status_code == 200, path
        assert not EXTERNAL.search(r.text), f"{path} loads from another host: {EXTERNAL.search(r.text)}"
        for asset in re.findall(r"""(?:src|href)=["'](/[^"']+)["']""", r.text):
            assert client.get(asset).status_code == 200, (path, asset)
    assert "cdn.jsdelivr" not in client.get("/docs").text
    assert client.get("/openapi.json").json()["paths"]["/api/layouts"]["post"]["requestBody"]["content"]["multipart/form-data"]


def test_viewer_page_is_the_viser_client_and_each_plan_has_its_own_address(make_api_client: Callable[..., Any]) -> None:
    """viser's client opens its websocket on its page's path: the plan in the path reaches the relay of that tab only."""
    client = make_api_client()
    r = client.get("/viewer/", params={"plan": 3}, follow_redirects=False)
    assert r.status_code == 307 and r.headers["location"] == "/viewer/plans/3/"
    r = client.get("/viewer/plans/3/")
    assert r.status_code == 200 and "<title>Viser</title>" in r.text
    assert "set-cookie" not in r.headers
    assert client.get("/viewer/").status_code == 200
    r = client.get("/viewer/plans/0/")
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "path.plan_id"
