"""The web page in headless Chromium (Debian's), driven by Playwright for Python, against a
live routelore server that has history and a trained model (scripts/ci/browser.sh starts one).

It opens the page, checks the history list is newest first, picks a history route, waits
for the map, checks that the drawn path has one vertex per stop in the order POST /route
returned (each vertex at its stop's marker) and that the route view names the answer's
`travel_time_source`, toggles the driven order, routes a pasted request that asks for a
road path (`options.geometry`) from a server without an engine (the answer's warning is
shown, the straight path still matches the markers), starts a training job and watches
its progress reach success, then activates the new version. Any console error, uncaught exception, failed
request or 4xx/5xx response fails the test. Screenshots go to --screenshots.

With --road (a server with OSRM on the test street grid, scripts/ci/browser.sh starts one)
it instead routes a pasted request on the grid, across its river, and checks that the page
drew the answer's road path: more vertices than stops, starting at the station's marker and
passing every stop's marker in the order returned, and says so in the route view.
"""

import argparse
import json
import re
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
from osm_grid import lat_lon  # noqa: E402  (the test grid's own coordinates)

from playwright.sync_api import sync_playwright

# The drawn vertex and its stop's marker centre may differ by SVG rounding only.
PIXEL_TOLERANCE = 1.0


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--base", required=True)
    parser.add_argument("--chromium", default="/usr/bin/chromium")
    parser.add_argument("--screenshots", default="target/browser")
    parser.add_argument("--road", action="store_true", help="the road-path check (a server with OSRM on the grid)")
    args = parser.parse_args()
    shots = Path(args.screenshots)
    shots.mkdir(parents=True, exist_ok=True)
    problems = []
    started = time.monotonic()
    with sync_playwright() as p:
        # --no-sandbox: CI runs as root, where Chromium's sandbox refuses to start.
        browser = p.chromium.launch(executable_path=args.chromium, args=["--no-sandbox"])
        page = browser.new_page(viewport={"width": 1400, "height": 1100})
        page.on("console", lambda m: m.type == "error" and problems.append(f"console error: {m.text}"))
        page.on("pageerror", lambda e: problems.append(f"uncaught exception: {e}"))
        page.on("requestfailed", lambda r: problems.append(f"request failed: {r.method} {r.url} {r.failure}"))
        page.on("response", lambda r: r.status >= 400 and problems.append(f"{r.status}: {r.request.method} {r.url}"))
        try:
            if args.road:
                check_road_path(page, args.base, shots)
            else:
                check_route_view(page, args.base, shots)
                check_geometry_warning(page, shots)
                check_training_and_models(page, shots)
        finally:
            page.screenshot(path=str(shots / "last.png"), full_page=True)
            browser.close()
    if problems:
        print("browser test FAILED:\n  " + "\n  ".join(problems), file=sys.stderr)
        sys.exit(1)
    print(f"browser test passed in {time.monotonic() - started:.1f} s; screenshots in {shots}/")
    print("1 passed, 0 failed")


def is_call(method, path):
    def matches(response):
        url = response.url.split("?")[0]
        return response.request.method == method and re.search(path, url) is not None

    return matches


def check_straight_path(page, sequence):
    """The drawn path: one vertex per node, at each node's marker, in the order returned."""
    drawn = page.evaluate(
        """(sequence) => {
            const d = document.querySelector('path.rl-proposed').getAttribute('d');
            const numbers = d.match(/-?[0-9.]+/g).map(Number);
            const vertices = [];
            for (let i = 0; i + 1 < numbers.length; i += 2) vertices.push([numbers[i], numbers[i + 1]]);
            const markers = sequence.map((id) => {
                const m = document.querySelector(`path[data-stop="${CSS.escape(id)}"]`);
                if (!m) return null;
                // Leaflet leaves a marker far outside the view undrawn ("M0 0"): the map
                // is fitted to the stops, and a station far out may be one.
                if (m.getAttribute('d') === 'M0 0') return 'undrawn';
                const b = m.getBBox();
                return [b.x + b.width / 2, b.y + b.height / 2];
            });
            return {vertices, markers, stops: document.querySelectorAll('path[data-stop]').length};
        }""",
        sequence,
    )
    vertices, markers = drawn["vertices"], drawn["markers"]
    assert drawn["stops"] == len(sequence), f"{drawn['stops']} markers for {len(sequence)} nodes"
    assert len(vertices) == len(sequence), f"the path has {len(vertices)} vertices for {len(sequence)} nodes"
    for i, (vertex, marker, stop) in enumerate(zip(vertices, markers, sequence)):
        assert marker is not None, f"no marker for {stop}"
        if marker == "undrawn":
            assert i == 0, f"stop {stop} is outside the map's view"
            continue
        dx, dy = vertex[0] - marker[0], vertex[1] - marker[1]
        assert (dx * dx + dy * dy) ** 0.5 <= PIXEL_TOLERANCE, f"vertex {i} is not at stop {stop}: {vertex} vs {marker}"


def check_source_shown(page, answer):
    """The route view names where the answer's travel times came from."""
    source = answer["travel_time_source"]
    page.wait_for_function(
        "(source) => document.querySelector('#route-summary').innerText.split(/\\s+/).join(' ')"
        ".includes('travel times from ' + source + ' ')",
        arg=source,
    )


def check_geometry_warning(page, shots):
    """A pasted request asking for a road path, on a server without an engine: the answer
    has no geometry and says why, the page shows that warning without a console error, and
    the straight path still runs through the markers."""
    request = page.evaluate("() => fetch('/history?limit=1').then((r) => r.json())")
    route_id = request["routes"][0]["route_id"]
    stored = page.evaluate("(id) => fetch('/history/' + encodeURIComponent(id)).then((r) => r.json())", route_id)
    body = stored["request"]
    body.pop("travel_times", None)
    body["options"] = {"geometry": True}
    page.fill("#paste", json.dumps(body))
    with page.expect_response(is_call("POST", r"/route$")) as got_route:
        page.click("#paste-route")
    answer = got_route.value
    assert answer.status == 200, answer.text()
    answer = answer.json()
    assert "geometry" not in answer, "a geometry without an engine"
    assert any(w.startswith("no geometry") for w in answer["warnings"]), answer["warnings"]
    page.wait_for_function(
        "() => document.querySelector('#route-summary').innerText.includes('no geometry')"
    )
    check_source_shown(page, answer)
    assert answer["travel_time_source"] == "great_circle", answer["travel_time_source"]
    assert page.locator("path.rl-road").count() == 0
    check_straight_path(page, answer["sequence"])
    page.screenshot(path=str(shots / "geometry-warning.png"), full_page=True)


def check_road_path(page, base, shots):
    """The page on a server with an engine asks for the road path and draws it."""
    page.goto(base + "/")
    page.wait_for_selector("#h-routes button")
    assert page.get_attribute('meta[name="routelore-road-geometry"]', "content") == "osrm"

    def node(node_id, x, y):
        lat, lng = lat_lon(x, y)
        return {"id": node_id, "lat": lat, "lng": lng}

    station = node("ST", 0.0, 0.0)
    station["code"] = "DGRID"
    # On streets both sides of the river (the tour crosses it at the bridge, x = 1,500 m).
    stops = [node("A", 300.0, 0.0), node("B", 700.0, 400.0), node("N1", 1200.0, 1500.0), node("N2", 400.0, 1300.0)]
    page.fill("#paste", json.dumps({"route_id": "grid", "station": station, "stops": stops}))
    with page.expect_response(is_call("POST", r"/route$")) as got_route:
        page.click("#paste-route")
    answer = got_route.value
    assert answer.status == 200, answer.text()
    assert json.loads(answer.request.post_data)["options"].get("geometry") is True, "the page did not ask"
    answer = answer.json()
    assert answer["travel_time_source"] == "osrm", answer
    line = answer["geometry"]["coordinates"]
    page.wait_for_selector("path.rl-road")
    check_source_shown(page, answer)
    page.wait_for_function("() => document.querySelector('#route-summary').innerText.includes('along the roads')")
    drawn = page.evaluate(
        """(sequence) => {
            const d = document.querySelector('path.rl-road').getAttribute('d');
            const numbers = d.match(/-?[0-9.]+/g).map(Number);
            const vertices = [];
            for (let i = 0; i + 1 < numbers.length; i += 2) vertices.push([numbers[i], numbers[i + 1]]);
            const markers = sequence.map((id) => {
                const b = document.querySelector(`path[data-stop="${CSS.escape(id)}"]`).getBBox();
                return [b.x + b.width / 2, b.y + b.height / 2];
            });
            return {vertices, markers, straight: document.querySelectorAll('path.rl-proposed:not(.rl-road)').length};
        }""",
        answer["sequence"],
    )
    vertices, markers = drawn["vertices"], drawn["markers"]
    assert drawn["straight"] == 0, "straight segments drawn beside the road path"
    assert len(vertices) > len(answer["sequence"]), f"{len(vertices)} vertices for a {len(line)}-position line"
    # (The station's marker is the first; the stops snap onto their streets, within a pixel.)
    at = 0
    for stop, marker in zip(answer["sequence"], markers):
        near = [k for k in range(at, len(vertices)) if ((vertices[k][0] - marker[0]) ** 2 + (vertices[k][1] - marker[1]) ** 2) ** 0.5 <= 2.0]
        assert near, f"the drawn road path does not pass {stop} after vertex {at}"
        assert stop != "ST" or near[0] == 0, "the path does not start at the station"
        at = near[0]
    page.screenshot(path=str(shots / "road-path.png"), full_page=True)


def check_route_view(page, base, shots):
    page.goto(base + "/")
    page.wait_for_selector("#h-routes button")
    # Newest first: each listed date on or before the one above it, undated routes last.
    labels = page.eval_on_selector_all("#h-routes button", "bs => bs.map((b) => b.textContent)")
    dates = [label.split(" ")[0] for label in labels]
    dated = [d for d in dates if d != "no"]
    assert dated == sorted(dated, reverse=True), f"the history list is not newest first: {dates}"
    assert dates[: len(dated)] == dated, f"an undated route before a dated one: {dates}"
    first = page.locator("#h-routes button").first
    with page.expect_response(is_call("GET", r"/history/[^/]+$")) as got_history:
        with page.expect_response(is_call("POST", r"/route$")) as got_route:
            first.click()
    actual = got_history.value.json()["actual_sequence"]
    route = got_route.value
    assert route.status == 200, route.text()
    sequence = route.json()["sequence"]
    page.wait_for_selector("path.rl-proposed")
    assert sorted(sequence) == sorted(actual), "the proposal and the driven order have other stops"
    check_straight_path(page, sequence)
    check_source_shown(page, route.json())

    # The score against the driven order, the zone sequence and the transition counts.
    page.wait_for_function(
        "() => /score vs driven\\s*\\d+\\.\\d{4}/.test(document.querySelector('#route-summary').innerText)"
    )
    zones = page.locator("#zone-sequence li").count()
    assert zones == len(route.json()["zone_sequence"]), f"{zones} zones shown"
    assert page.locator("#transitions tbody td").count() == 6
    # The schedule, when the server's POST /route answers with one.
    schedule = route.json().get("schedule")
    if schedule is not None:
        page.wait_for_selector("#schedule-block:not([hidden])")
        rows = page.locator("#schedule tbody tr").count()
        assert rows == len(schedule), f"{rows} schedule rows for {len(schedule)} entries"

    # Hovering a stop names it, its zone and its place in both orders.
    # (A stop whose marker no other covers, so the mouse reaches it.)
    k = page.evaluate(
        """(sequence) => sequence.findIndex((id, i) => {
            const m = document.querySelector(`path[data-stop="${CSS.escape(id)}"]`);
            const r = m.getBoundingClientRect();
            return i > 0 && document.elementFromPoint(r.x + r.width / 2, r.y + r.height / 2) === m;
        })""",
        sequence,
    )
    assert k > 0, "every stop marker is covered by another"
    stop = sequence[k]
    box = page.evaluate(
        """(id) => { const r = document.querySelector(`path[data-stop="${CSS.escape(id)}"]`).getBoundingClientRect();
                     return [r.x + r.width / 2, r.y + r.height / 2]; }""",
        stop,
    )
    page.mouse.move(box[0], box[1])
    tip = page.wait_for_selector(".leaflet-tooltip")
    text = tip.inner_text()
    assert stop in text and f"proposed #{k}" in text and f"driven #{actual.index(stop)}" in text, text
    page.mouse.move(5, 5)

    # The driven order, toggled on and off.
    assert page.locator("path.rl-driven").count() == 0
    page.check("#show-driven")
    page.wait_for_selector("path.rl-driven")
    d = page.get_attribute("path.rl-driven", "d")
    assert len(re.findall(r"-?[0-9.]+", d)) == 2 * len(actual), "the driven path misses stops"
    page.screenshot(path=str(shots / "route.png"), full_page=True)
    page.uncheck("#show-driven")
    page.wait_for_selector("path.rl-driven", state="detached")
    page.check("#show-driven")


def check_training_and_models(page, shots):
    page.click('.tab[data-view="training"]')
    page.wait_for_selector(".t-station")
    page.fill("#t-iterations", "150")
    page.fill("#t-epochs1", "2")
    page.fill("#t-epochs2", "2")
    page.select_option("#t-activate", "never")
    with page.expect_response(is_call("POST", r"/train$")) as got_job:
        page.click("#t-start")
    assert got_job.value.status == 202, got_job.value.text()
    seen = []
    deadline = time.monotonic() + 180
    while True:
        status = page.inner_text("#job-status")
        phase = page.inner_text("#job-phase")
        if (status, phase) not in seen:
            seen.append((status, phase))
        if status in ("succeeded", "failed", "cancelled"):
            break
        assert time.monotonic() < deadline, f"the job did not finish: {seen}"
        time.sleep(0.1)
    print("job went through:", " -> ".join(f"{s} ({p})" for s, p in seen))
    assert seen[-1][0] == "succeeded", seen
    assert len(seen) > 1, f"no progress was seen before the end: {seen}"
    value = page.eval_on_selector("#job-progress", "p => [p.value, p.max]")
    assert value[0] == value[1], f"the progress bar ends at {value}"
    model = page.inner_text("#job-model")
    version = int(re.search(r"version (\d+)", model).group(1))
    page.screenshot(path=str(shots / "training.png"), full_page=True)

    page.click('.tab[data-view="models"]')
    row = page.wait_for_selector(f'#models tr[data-version="{version}"]')
    assert "active" not in row.inner_text().split(), "the new version is active before activation"
    with page.expect_response(is_call("POST", rf"/models/{version}/activate$")) as got_activate:
        page.click(f'#models tr[data-version="{version}"] button.activate')
    assert got_activate.value.status == 200, got_activate.value.text()
    page.wait_for_selector(f'#models tr[data-version="{version}"] .badge.active')
    page.wait_for_selector(f'#models tr[data-version="{version}"] .badge.serving')
    head = page.inner_text("#models-head")
    assert f"active version: {version}" in head, head
    page.screenshot(path=str(shots / "models.png"), full_page=True)


if __name__ == "__main__":
    main()
