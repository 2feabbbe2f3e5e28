"""Browser tests: Debian's chromium driven by Playwright against a real uvicorn server on a loopback port.

Upload an example layout, plan, verify, download an export; open the viewer, step
forward, see the simulated reading rise when the probe passes a virtual leak; edit a
fitting type. Screenshots of the main pages go to ``test-artifacts/`` (gitignored).
"""

from __future__ import annotations

import json
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from db.engine import connect, sqlite_url
from db.migrate import upgrade
from db.seed import seed
from tests.conftest import EXAMPLES, ROOT

pytestmark = pytest.mark.browser

CHROMIUM = Path("/usr/bin/chromium")
ARTIFACTS = ROOT / "test-artifacts"
TOKEN = "browser-test-editor-token-0123456789"
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, Any]]:
    """A real uvicorn server on a free loopback port, on a fresh seeded SQLite database: its address and its app."""
    from server.app import create_app
    from server.background import BackgroundServer
    from sniffpath.settings import get_settings

    url = sqlite_url(tmp_path_factory.mktemp("web") / "sniffpath.db")
    upgrade(url)
    db = connect(url)
    seed(db)
    db.dispose()
    with BackgroundServer(
        create_app(get_settings(database_url=url, api_tokens=f"{TOKEN}:editor")), "/api/sensor-profiles"
    ) as running:
        yield running.base_url, running.app


@pytest.fixture(scope="module")
def server(served: tuple[str, Any]) -> str:
    """The address of the real server."""
    return str(served[0])


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    if not CHROMIUM.exists():
        pytest.skip("Debian's chromium is not installed (apt-get install chromium)")
    sync_api = pytest.importorskip("playwright.sync_api")
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        yield b
        b.close()


@pytest.fixture
def page(browser: Any) -> Iterator[Any]:
    context = browser.new_context(viewport={"width": 1400, "height": 1000}, accept_downloads=True)
    pg = context.new_page()
    pg.set_default_timeout(30_000)
    yield pg
    context.close()


def shot(page: Any, name: str, full_page: bool = True) -> Path:
    ARTIFACTS.mkdir(exist_ok=True)
    path = ARTIFACTS / f"{name}.png"
    page.screenshot(path=str(path), full_page=full_page)
    return path


def hide_webgl_toast(page: Any) -> None:
    """Hide chromium's "Software WebGL rendering detected" notice (software WebGL is what this machine has), for a clean screenshot."""
    page.evaluate(
        """() => { for (const el of document.querySelectorAll('[role=alert]'))
               if (el.textContent.includes('Software WebGL rendering detected')) el.style.display = 'none'; }"""
    )


def gui_input(page: Any, label: str) -> Any:
    """The text box of the viser GUI row labelled ``label``."""
    return page.locator(
        f"xpath=//label[normalize-space()='{label}']/ancestor::div[.//input[@type='text']][1]//input[@type='text']"
    ).first


def api(base: str, method: str, path: str, body: Any = None) -> Any:
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(base + path, data=data, method=method)
    req.add_header("Authorization", f"Bearer {TOKEN}")
    if data is not None:
        req.add_header("Content-Type", "application/json")
    with urllib.request.urlopen(req, timeout=240) as r:
        return json.loads(r.read() or b"null")


def test_upload_plan_verify_and_download_an_export(server: str, page: Any, tmp_path: Path) -> None:
    page.goto(f"{server}/#token={TOKEN}")
    # A bad layout: the problem is shown with its field path.
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        "format: sniffpath.layout/1\nname: bad\ncomponents:\n  - id: p\n    type: pipe\n    outer_diameter: 6\n    axis: [[0, 0, 0]]\n"
    )
    page.set_input_files("#file", str(bad))
    page.locator("#upload-errors code", has_text="components[0].axis").wait_for()
    assert "needs at least 2 points" in page.locator("#upload-errors").inner_text()

    page.set_input_files("#file", str(EXAMPLES / "paper-bend.yaml"))
    page.get_by_text("Stored “paper validation case 2: pipe-bend demonstrator”").wait_for()
    page.select_option("#sensor", "ASM-310")
    page.fill("#rate", "20")
    page.click("#plan-button")
    page.get_by_text("Planned #").wait_for(timeout=180_000)
    assert page.locator("#plans tbody tr").count() == 1
    assert "poses" in page.locator("#plan-progress").inner_text()  # the background job's progress lines

    page.click("#plans tbody tr >> nth=0 >> button.verify")
    page.locator("#verdict-plan").wait_for(timeout=120_000)
    assert page.locator("#verdict-plan").inner_text() in ("VERIFIED", "NOT VERIFIED")
    assert page.locator("#verdict-baseline").count() == 1
    assert page.locator("#features tbody tr").count() >= 4 + 3  # four sealing circles per union, one row per pipe run at least
    page.wait_for_timeout(300)
    shot(page, "plan-page")

    page.select_option("#export-format", "csv")
    with page.expect_download() as info:
        page.click("#export-link")
    download = info.value
    assert download.suggested_filename == "paper-validation-case-2-pipe-bend-demonstrator.csv"
    saved = tmp_path / download.suggested_filename
    download.save_as(str(saved))
    assert saved.read_text().startswith("index,time_s,x_m,y_m,z_m,qx,qy,qz,qw")


def test_viewer_steps_and_the_reading_rises_past_a_virtual_leak(server: str, page: Any) -> None:
    layouts = [x for x in api(server, "GET", "/api/layouts") if x["name"].startswith("paper validation case 2")]
    if not layouts:
        layout_id = api(server, "POST", "/api/layouts", json.loads((EXAMPLES / "paper-bend.json").read_text()))["id"]
    else:
        layout_id = layouts[0]["id"]
    plan = api(server, "POST", "/api/plans", {"layout_id": layout_id, "sensor": "ASM-310"})
    poses = plan["plan"]["poses"]
    at_union = next(i for i, p in enumerate(poses) if p["component_id"] == "union_low")

    page.goto(f"{server}/viewer/?plan={plan['id']}")
    page.get_by_text(f"Pose 1 of {len(poses)}").wait_for(timeout=60_000)
    page.get_by_role("button", name="Next").click()
    page.get_by_text(f"Pose 2 of {len(poses)}").wait_for()
    page.keyboard.press("ArrowRight")  # the hotkey steps too
    page.get_by_text(f"Pose 3 of {len(poses)}").wait_for()

    # Jump to the union, put a 50 mln/min leak at its nearest sealing circle: the reading rises after the delay.
    pose_box = gui_input(page, "Pose")
    pose_box.fill(str(at_union))
    pose_box.press("Enter")
    page.get_by_text(f"Pose {at_union + 1} of").wait_for()
    page.get_by_text("Component: union_low").wait_for()
    rate = gui_input(page, "Rate (mln/min)")
    rate.fill("50")
    rate.press("Enter")
    page.get_by_role("button", name="Place leak").click()
    page.get_by_text("Leak: gap 50 mln/min at union_low").wait_for()
    page.get_by_text("DETECTED", exact=True).wait_for(timeout=30_000)
    reading = page.get_by_text("Reading:").inner_text()
    assert float(reading.split("Reading:")[1].split("ppm")[0]) >= 50.0
    page.wait_for_timeout(500)
    hide_webgl_toast(page)
    assert page.get_by_text("Software WebGL rendering detected").is_visible() is False
    shot(page, "viewer", full_page=False)

    page.get_by_role("button", name="Remove leak").click()
    page.get_by_text("Leak: none").wait_for()


def test_edit_a_fitting_type(server: str, page: Any) -> None:
    page.goto(f"{server}/editor#token={TOKEN}")
    page.locator("#types li", has_text="HyLok CUA-4-STEL").click()
    page.locator("#features tr").nth(3).wait_for()
    assert page.locator("#features tr").count() == 4
    page.fill("#f-notes", "edited in the browser test")
    page.locator("#features tr").nth(0).locator(".f-radius").fill("3.5")
    page.click("#save")
    page.get_by_text("Saved “HyLok CUA-4-STEL” (version 2).").wait_for()
    shot(page, "editor-page")
    stored = next(t for t in api(server, "GET", "/api/fitting-types") if t["name"] == "HyLok CUA-4-STEL")
    full = api(server, "GET", f"/api/fitting-types/{stored['id']}")
    assert full["notes"] == "edited in the browser test" and full["version"] == 2
    assert full["sealing_features"][0]["params"]["radius"] == pytest.approx(3.5)
    # A bad edit is refused with the field path, and nothing changes.
    page.locator("#features tr").nth(0).locator(".f-radius").fill("0")
    page.click("#save")
    page.locator("#errors code", has_text="sealing_features[0].params.radius").wait_for()
    assert api(server, "GET", f"/api/fitting-types/{stored['id']}")["version"] == 2


def test_two_browsers_keep_their_own_guidance_state(server: str, browser: Any) -> None:
    layouts = [x for x in api(server, "GET", "/api/layouts") if x["name"].startswith("paper validation case 2")]
    layout_id = (
        layouts[0]["id"]
        if layouts
        else api(server, "POST", "/api/layouts", json.loads((EXAMPLES / "paper-bend.json").read_text()))["id"]
    )
    plan = api(server, "POST", "/api/plans", {"layout_id": layout_id, "sensor": "XXS-H2"})
    n = len(plan["plan"]["poses"])
    contexts = [browser.new_context(viewport={"width": 1200, "height": 900}) for _ in range(2)]
    try:
        first, second = (c.new_page() for c in contexts)
        for pg in (first, second):
            pg.set_default_timeout(30_000)
            pg.goto(f"{server}/viewer/?plan={plan['id']}")
            pg.get_by_text(f"Pose 1 of {n}").wait_for(timeout=60_000)
        for _ in range(3):
            first.get_by_role("button", name="Next").click()
        first.get_by_text(f"Pose 4 of {n}").wait_for()
        second.get_by_role("button", name="Next").click()
        second.get_by_text(f"Pose 2 of {n}").wait_for()
        # Each browser moved its own probe only.
        assert first.get_by_text(f"Pose 4 of {n}").count() == 1
        assert second.get_by_text(f"Pose 4 of {n}").count() == 0
    finally:
        for c in contexts:
            c.close()


def _bend_layout(server: str) -> int:
    layouts = [x for x in api(server, "GET", "/api/layouts") if x["name"].startswith("paper validation case 2")]
    if layouts:
        return int(layouts[0]["id"])
    return int(api(server, "POST", "/api/layouts", json.loads((EXAMPLES / "paper-bend.json").read_text()))["id"])


def test_two_tabs_opened_together_each_open_their_own_plan(server: str, browser: Any) -> None:
    """Tabs share cookies and storage; the plan travels in each tab's own page address."""
    layout_id = _bend_layout(server)
    plans = [api(server, "POST", "/api/plans", {"layout_id": layout_id, "sensor": s}) for s in ("ASM-310", "XXS-H2")]
    context = browser.new_context(viewport={"width": 1200, "height": 900})
    try:
        tabs = [context.new_page() for _ in plans]
        for tab, plan in zip(tabs, plans, strict=True):
            tab.set_default_timeout(60_000)
            tab.goto(f"{server}/viewer/?plan={plan['id']}", wait_until="commit")  # both load at once
        for tab, plan in zip(tabs, plans, strict=True):
            assert f"/viewer/plans/{plan['id']}/" in tab.url
            tab.get_by_text(f"Sensor {plan['sensor']}").wait_for()
            tab.get_by_text(f"Pose 1 of {len(plan['plan']['poses'])}").wait_for()
        tabs[0].get_by_role("button", name="Next").click()
        tabs[0].get_by_text(f"Pose 2 of {len(plans[0]['plan']['poses'])}").wait_for()
        assert tabs[1].get_by_text("Sensor ASM-310").count() == 0
    finally:
        context.close()


def _session_of(app: Any, plan_id: int) -> Any:
    hub = app.state.viewer_hub
    with hub._lock:  # the test reads the hub's own table of sessions
        sessions = [s for s in hub.sessions.values() if s.prepared is not None and s.prepared.plan_id == plan_id]
    assert len(sessions) == 1
    return sessions[0]


def _probe_at(session: Any, position: Any) -> bool:
    import numpy as np

    probe = session.nodes["probe"]
    return bool(np.allclose(np.asarray(probe.position, dtype=float), np.asarray(position, dtype=float), atol=1e-6))


def test_a_large_generated_plant_loads_and_steps(served: tuple[str, Any], page: Any) -> None:
    """800 fittings (the bench covers 5,000): the scene loads, steps pose by pose and jumps far along the path."""
    from planner.examples import electrolyzer
    from web.scene import CHUNK_POSES

    server, app = served
    layout_id = api(server, "POST", "/api/layouts", electrolyzer(800, seed=1))["id"]
    plan = api(server, "POST", "/api/plans", {"layout_id": layout_id})
    poses = plan["plan"]["poses"]
    n = len(poses)
    assert n > 10 * CHUNK_POSES

    page.goto(f"{server}/viewer/plans/{plan['id']}/")
    page.get_by_text(f"Pose 1 of {n}").wait_for(timeout=120_000)
    session = _session_of(app, plan["id"])
    assert _probe_at(session, poses[0]["position"])
    assert session.nodes["detail_path"] is not None and session.nodes["chunk0"].visible is False

    page.get_by_role("button", name="Next").click()
    page.get_by_text(f"Pose 2 of {n}").wait_for()
    assert _probe_at(session, poses[1]["position"])
    page.keyboard.press("ArrowRight")
    page.get_by_text(f"Pose 3 of {n}").wait_for()
    assert _probe_at(session, poses[2]["position"])

    # Far along the path: the probe is there, and the full-resolution window moved with it.
    far = n // 2
    pose_box = gui_input(page, "Pose")
    pose_box.fill(str(far))
    pose_box.press("Enter")
    page.get_by_text(f"Pose {far + 1} of {n}").wait_for()
    assert _probe_at(session, poses[far]["position"])
    assert session.window.start <= far <= session.window.stop
    assert session.nodes["chunk0"].visible is True and session.nodes[f"chunk{far // CHUNK_POSES}"].visible is False
    page.get_by_text(f"Component: {poses[far]['component_id'] or 'transit'}").wait_for()
    page.get_by_role("button", name="Previous").click()
    page.get_by_text(f"Pose {far} of {n}").wait_for()
    assert _probe_at(session, poses[far - 1]["position"])
    hide_webgl_toast(page)
    shot(page, "viewer-large", full_page=False)


def test_with_token_reads_the_viewer_opens_only_with_a_token(tmp_path_factory: pytest.TempPathFactory, browser: Any) -> None:
    """SNIFFPATH_READ_ACCESS=token: the viewer's websocket needs the token too. viser's client cannot send a header;
    the page mirrors the address's #token= into the site's cookie, which the handshake carries."""
    from server.app import create_app
    from server.background import BackgroundServer
    from sniffpath.settings import get_settings

    url = sqlite_url(tmp_path_factory.mktemp("token-reads") / "sniffpath.db")
    upgrade(url)
    db = connect(url)
    seed(db)
    db.dispose()
    settings = get_settings(database_url=url, api_tokens=f"{TOKEN}:editor", read_access="token")
    with BackgroundServer(create_app(settings), "/api/health") as running:
        base = running.base_url
        layout_id = api(base, "POST", "/api/layouts", json.loads((EXAMPLES / "paper-bend.json").read_text()))["id"]
        plan = api(base, "POST", "/api/plans", {"layout_id": layout_id, "repair": False})
        n = len(plan["plan"]["poses"])
        for with_token in (False, True):
            context = browser.new_context(viewport={"width": 1200, "height": 900})
            try:
                pg = context.new_page()
                pg.goto(f"{base}/viewer/plans/{plan['id']}/" + (f"#token={TOKEN}" if with_token else ""))
                pose_1 = pg.get_by_text(f"Pose 1 of {n}")
                if with_token:
                    pose_1.wait_for(timeout=60_000)
                    assert "token=" not in pg.url  # the secret leaves the address bar
                else:
                    pg.wait_for_timeout(8_000)  # viser keeps retrying; the handshake is refused every time
                    assert pose_1.count() == 0
            finally:
                context.close()
