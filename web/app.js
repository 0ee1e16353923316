// The routelore page: plain script over this server's own API (no framework, no build).
// Every request goes to this origin; the map is Leaflet's, drawing vector layers on the
// stops' coordinates, over tiles only when the server was started with --map-tiles.
"use strict";

(function () {
  const $ = (id) => document.getElementById(id);

  // ---- the API ----

  /** A request to this server; resolves to the JSON body, rejects with the problem. */
  async function api(method, path, body) {
    const init = { method, headers: { Accept: "application/json" } };
    if (body !== undefined) {
      init.headers["Content-Type"] = "application/json";
      init.body = JSON.stringify(body);
    }
    const response = await fetch(path, init);
    const text = await response.text();
    let json = null;
    try {
      json = text ? JSON.parse(text) : null;
    } catch (_) {
      json = null;
    }
    if (!response.ok) {
      const problem = json || {};
      const where = problem.field ? ` (${problem.field})` : "";
      throw new Error(`${method} ${path}: ${response.status} ${problem.detail || text}${where}`);
    }
    return json;
  }

  function showStatus(message, kind) {
    const status = $("status");
    status.textContent = message;
    status.className = kind || "";
    status.hidden = !message;
  }

  /** Runs an action, showing its failure on the page (not the console: it is the user's). */
  function guarded(action) {
    return async (...args) => {
      try {
        await action(...args);
      } catch (err) {
        showStatus(err.message || String(err));
      }
    };
  }

  function el(tag, text, className) {
    const node = document.createElement(tag);
    if (text !== undefined && text !== null) node.textContent = String(text);
    if (className) node.className = className;
    return node;
  }

  function clear(node) {
    while (node.firstChild) node.removeChild(node.firstChild);
  }

  // ---- colours: one per zone, the same on every draw ----

  function zoneColour(zone) {
    if (!zone) return "#888";
    // FNV-1a of the zone id, its hue spread by the golden angle.
    let h = 0x811c9dc5;
    for (let i = 0; i < zone.length; i++) {
      h ^= zone.charCodeAt(i);
      h = Math.imul(h, 0x01000193) >>> 0;
    }
    const hue = Math.round((h % 1000) * 137.508) % 360;
    return `hsl(${hue}, 65%, 42%)`;
  }

  // ---- tabs ----

  const loaders = {};
  function showView(name) {
    for (const tab of document.querySelectorAll(".tab")) {
      tab.setAttribute("aria-selected", String(tab.dataset.view === name));
    }
    for (const view of document.querySelectorAll(".view")) {
      view.hidden = view.id !== `view-${name}`;
    }
    if (name === "route" && map) map.invalidateSize();
    if (loaders[name]) guarded(loaders[name])();
  }

  // ---- the map ----

  let map = null;
  let layers = null;

  function initMap() {
    map = L.map("map", { zoomSnap: 0.25, preferCanvas: false }).setView([0, 0], 2);
    const tiles = document.querySelector('meta[name="routelore-map-tiles"]').content;
    if (tiles) {
      L.tileLayer(tiles, { maxZoom: 19, attribution: "tiles: " + new URL(tiles.replace(/\{s\}\./, "")).host }).addTo(map);
    }
    layers = {
      proposed: L.layerGroup().addTo(map),
      driven: L.layerGroup(),
      stops: L.layerGroup().addTo(map),
    };
  }

  // ---- the route view ----

  /** What is drawn: the request, its driven order (or null), the response. */
  let current = null;
  let historyCursor = null;

  async function loadStations() {
    const stats = await api("GET", "/history/stats");
    for (const select of [$("h-station")]) {
      const keep = select.value;
      clear(select);
      select.appendChild(el("option", "all")).value = "";
      for (const s of stats.stations) {
        const option = el("option", `${s.station_code} (${s.routes})`);
        option.value = s.station_code;
        select.appendChild(option);
      }
      select.value = keep;
    }
    const boxes = $("t-stations");
    clear(boxes);
    for (const s of stats.stations) {
      const label = el("label", null, "check");
      const box = el("input");
      box.type = "checkbox";
      box.value = s.station_code;
      box.checked = true;
      box.className = "t-station";
      label.appendChild(box);
      label.appendChild(document.createTextNode(` ${s.station_code} (${s.routes} routes)`));
      boxes.appendChild(label);
    }
    return stats;
  }

  async function listHistory(more) {
    const params = new URLSearchParams();
    if ($("h-station").value) params.set("station", $("h-station").value);
    if ($("h-from").value) params.set("from_date", $("h-from").value);
    if ($("h-to").value) params.set("to_date", $("h-to").value);
    params.set("limit", "50");
    if (more && historyCursor) params.set("cursor", historyCursor);
    const page = await api("GET", `/history?${params}`);
    const list = $("h-routes");
    if (!more) clear(list);
    for (const r of page.routes) {
      const item = el("li");
      const button = el("button", `${r.date || "no date"} ${r.station_code} ${r.stop_count - 1} stops ${r.label || ""}`);
      button.type = "button";
      button.title = r.route_id;
      button.dataset.routeId = r.route_id;
      button.addEventListener("click", guarded(() => pickHistory(r.route_id)));
      item.appendChild(button);
      list.appendChild(item);
    }
    if (!more && page.routes.length === 0) list.appendChild(el("li", "no stored routes match", "muted"));
    historyCursor = page.next_cursor;
    $("h-more").hidden = !historyCursor;
    showStatus("");
  }

  async function pickHistory(routeId) {
    for (const b of document.querySelectorAll("#h-routes button")) {
      b.setAttribute("aria-current", String(b.dataset.routeId === routeId));
    }
    showStatus(`loading ${routeId}...`, "info");
    const route = await api("GET", `/history/${encodeURIComponent(routeId)}`);
    await routeAndDraw(route.request, route.actual_sequence, `${route.route_id} (${route.station_code}, ${route.date || "no date"}, ${route.label || "unlabelled"})`);
  }

  async function routePasted() {
    let parsed;
    try {
      parsed = JSON.parse($("paste").value);
    } catch (err) {
      throw new Error(`the pasted text is not JSON: ${err.message}`);
    }
    // A GET /history/{route_id} answer works too: its request, with its driven order.
    if (parsed && parsed.request && parsed.actual_sequence) {
      await routeAndDraw(parsed.request, parsed.actual_sequence, parsed.route_id || "pasted route");
    } else {
      await routeAndDraw(parsed, null, (parsed && parsed.route_id) || "pasted request");
    }
  }

  /** Whether this server has a road-routing engine, so POST /route can give road paths. */
  function roadPaths() {
    return document.querySelector('meta[name="routelore-road-geometry"]').content === "osrm";
  }

  async function routeAndDraw(request, actual, title) {
    const body = Object.assign({}, request);
    body.options = Object.assign({}, request.options || {}, { method: $("method").value });
    // The road path of the order when the server can give one (a request that says
    // otherwise, pasted with its own options.geometry, keeps its choice).
    if (roadPaths() && (body.options.geometry === undefined || body.options.geometry === null)) {
      body.options.geometry = true;
    }
    showStatus("routing...", "info");
    const response = await api("POST", "/route", body);
    current = { request: body, actual, response, title, score: null };
    draw();
    showDetails();
    showStatus("");
    if (actual) {
      current.score = await scoreAgainstDriven(body, actual, response.sequence);
      showDetails();
    }
  }

  /** The LMRRC score of the proposal against the driven order (null: not scorable). */
  async function scoreAgainstDriven(request, actual, sequence) {
    if (!request.travel_times || Array.isArray(request.travel_times)) {
      return { score: null, reason: "no travel times by stop id: not scored" };
    }
    const id = request.route_id || "route";
    const positions = (order) => Object.fromEntries(order.map((stop, i) => [stop, i]));
    const result = await api("POST", "/score", {
      actual_sequences: { [id]: { actual: positions(actual) } },
      proposed_sequences: { [id]: { proposed: positions(sequence) } },
      travel_times: { [id]: request.travel_times },
    });
    return result.routes[id] || { score: null, reason: "not scored" };
  }

  function nodesOf(request) {
    const station = request.station;
    const stationId = station.id || station.code;
    const nodes = new Map([[stationId, { id: stationId, lat: station.lat, lng: station.lng, zone: null, station: true }]]);
    for (const s of request.stops) {
      nodes.set(s.id, { id: s.id, lat: s.lat, lng: s.lng, zone: s.zone_id || null, station: false });
    }
    return nodes;
  }

  function draw() {
    const { request, actual, response } = current;
    const nodes = nodesOf(request);
    const sequence = response.sequence;
    const proposedAt = new Map(sequence.map((id, i) => [id, i]));
    const drivenAt = new Map((actual || []).map((id, i) => [id, i]));
    for (const group of Object.values(layers)) group.clearLayers();
    const point = (id) => {
      const n = nodes.get(id);
      return [n.lat, n.lng];
    };
    const road = response.geometry && Array.isArray(response.geometry.coordinates) ? response.geometry.coordinates : null;
    // Runs of consecutive stops in one zone, in that zone's colour, under the straight path
    // (over a road path they would cut across the blocks; the markers keep the zones).
    let run = [];
    const flush = () => {
      if (run.length > 1) {
        const zone = nodes.get(run[run.length - 1]).zone;
        L.polyline(run.map(point), { color: zoneColour(zone), weight: 7, opacity: 0.55, className: "rl-zone-run", interactive: false }).addTo(layers.proposed);
      }
    };
    for (const id of road ? [] : sequence) {
      const zone = nodes.get(id).zone;
      if (run.length && nodes.get(run[run.length - 1]).zone !== zone) {
        flush();
        run = [];
      }
      run.push(id);
    }
    flush();
    // The proposed path: the engine's road path (GeoJSON [lon, lat], out and back) when
    // the answer has one, else one vertex per node, in the order POST /route returned. No
    // smoothing or clipping, so the drawn path keeps every vertex.
    if (road) {
      L.polyline(road.map(([lng, lat]) => [lat, lng]), { color: "#1f3b4d", weight: 3, smoothFactor: 0, noClip: true, className: "rl-proposed rl-road", interactive: false }).addTo(layers.proposed);
    } else {
      L.polyline(sequence.map(point), { color: "#1f3b4d", weight: 2, smoothFactor: 0, noClip: true, className: "rl-proposed", interactive: false }).addTo(layers.proposed);
    }
    $("legend").textContent = road
      ? "Proposed order: along the roads (the routing engine's path, out and back). Driven order: dashed. Station: black."
      : "Proposed order: solid, coloured by zone. Driven order: dashed. Station: black.";
    if (actual) {
      L.polyline(actual.map(point), { color: "#c2185b", weight: 2, dashArray: "6 5", smoothFactor: 0, noClip: true, className: "rl-driven", interactive: false }).addTo(layers.driven);
    }
    for (const n of nodes.values()) {
      const marker = L.circleMarker([n.lat, n.lng], {
        radius: n.station ? 8 : 5,
        color: n.station ? "#000" : "#fff",
        weight: 1.5,
        fillColor: n.station ? "#000" : zoneColour(n.zone),
        fillOpacity: 1,
        className: n.station ? "rl-station" : "rl-stop",
      });
      marker.bindTooltip(tooltip(n, proposedAt.get(n.id), drivenAt.get(n.id)), { direction: "top" });
      marker.addTo(layers.stops);
      marker.getElement().setAttribute("data-stop", n.id);
    }
    const toggle = $("show-driven");
    toggle.disabled = !actual;
    if (!actual) toggle.checked = false;
    setDriven(toggle.checked);
    // Fitted to the stops: a station far out (a depot on the edge of town) would shrink
    // them to a corner; it stays drawn, a zoom-out away.
    const stops = [...nodes.values()].filter((n) => !n.station);
    const bounds = L.latLngBounds((stops.length ? stops : [...nodes.values()]).map((n) => [n.lat, n.lng]));
    map.fitBounds(bounds, { padding: [20, 20] });
  }

  function tooltip(node, proposed, driven) {
    const box = el("div", null, "rl-tip");
    box.appendChild(el("b", node.station ? `${node.id} (station)` : node.id));
    box.appendChild(el("span", `zone ${node.zone || "none"}`));
    box.appendChild(el("br"));
    box.appendChild(el("span", `proposed #${proposed === undefined ? "-" : proposed}`));
    box.appendChild(el("br"));
    box.appendChild(el("span", `driven #${driven === undefined ? "-" : driven}`));
    return box;
  }

  function setDriven(on) {
    if (!map || !layers) return;
    if (on) layers.driven.addTo(map);
    else layers.driven.remove();
  }

  function seconds(s) {
    if (typeof s !== "number") return "";
    const sign = s < 0 ? "-" : "";
    const t = Math.round(Math.abs(s));
    const h = Math.floor(t / 3600);
    const m = Math.floor((t % 3600) / 60);
    const r = t % 60;
    return `${sign}${h}:${String(m).padStart(2, "0")}:${String(r).padStart(2, "0")}`;
  }

  function showDetails() {
    const { response, score, title, actual } = current;
    $("route-details").hidden = false;
    $("route-title").textContent = title;
    const summary = $("route-summary");
    clear(summary);
    const row = (term, value) => {
      summary.appendChild(el("dt", term));
      summary.appendChild(el("dd", value));
    };
    row("stops", response.sequence.length - 1);
    row("method", response.method);
    row("model version", response.model_version === null ? "none" : response.model_version);
    row("total travel time", `${seconds(response.total_travel_time_s)} (${Math.round(response.total_travel_time_s)} s)`);
    const sources = {
      request: "the request's own travel_times",
      osrm: "the road network (OSRM)",
      great_circle: "great-circle distance at the model's speed",
    };
    const source = response.travel_time_source;
    if (source) row("travel times from", `${source} (${sources[source] || "?"})`);
    row("path drawn", response.geometry ? "along the roads" : "straight lines between stops");
    row("solve", `${response.solve_ms.toFixed(1)} ms`);
    if (actual) {
      let text = "scoring...";
      if (score) text = score.score === null ? score.reason || "not scored" : `${score.score.toFixed(4)} (LMRRC, lower is better)`;
      row("score vs driven", text);
    }
    if (typeof response.duration_s === "number") row("back at the station", `${seconds(response.duration_s)} after the departure`);
    if (typeof response.total_late_s === "number" && response.total_late_s > 0) row("total lateness", seconds(response.total_late_s));
    if (response.warnings.length) row("warnings", response.warnings.join("; "));
    const zones = $("zone-sequence");
    clear(zones);
    for (const z of response.zone_sequence) {
      const item = el("li", z);
      item.style.background = zoneColour(z);
      zones.appendChild(item);
    }
    const t = response.transitions;
    const body = $("transitions").tBodies[0];
    clear(body);
    const tr = el("tr");
    for (const k of ["same", "next", "next2", "prev", "prev2", "far"]) tr.appendChild(el("td", t[k]));
    body.appendChild(tr);
    showSchedule(response);
  }

  /** The schedule, when the server's /route answers with one (arrival times, late stops). */
  function showSchedule(response) {
    const block = $("schedule-block");
    if (!Array.isArray(response.schedule)) {
      block.hidden = true;
      return;
    }
    block.hidden = false;
    const late = response.late_stops;
    let lateText = "";
    if (Array.isArray(late)) lateText = late.length ? `${late.length} late: ${late.join(", ")}` : "no stop is late";
    else if (typeof late === "number") lateText = late ? `${late} late stop(s)` : "no stop is late";
    $("late-stops").textContent = lateText;
    const body = $("schedule").tBodies[0];
    clear(body);
    response.schedule.forEach((entry, i) => {
      const tr = el("tr", null, entry.late_s > 0 ? "late" : "");
      // Times after the departure; with the clock time (UTC) when the request had one.
      const clock = (text) => (typeof text === "string" ? ` (${text.slice(11, 19)} UTC)` : "");
      for (const v of [i, entry.id, seconds(entry.arrival_s) + clock(entry.arrival), seconds(entry.wait_s), seconds(entry.departure_s) + clock(entry.departure), entry.late_s > 0 ? seconds(entry.late_s) : ""]) {
        tr.appendChild(el("td", v));
      }
      body.appendChild(tr);
    });
  }

  // ---- models ----

  async function loadModels() {
    const list = await api("GET", "/models");
    const text = (v) => (v === null || v === undefined ? "none" : v);
    $("models-head").textContent = `active version: ${text(list.active_version)}; this server routes with: ${text(list.serving_version)}`;
    $("serving").textContent = `serving model ${text(list.serving_version)}`;
    const body = $("models").tBodies[0];
    clear(body);
    for (const m of list.models) {
      const metrics = m.metrics || {};
      const training = (m.metadata && m.metadata.training) || {};
      const tr = el("tr", null, m.active ? "active-row" : "");
      tr.dataset.version = m.version;
      tr.appendChild(el("td", m.version));
      tr.appendChild(el("td", m.created_at.replace("T", " ").replace(/\.\d+Z$/, "Z")));
      const state = el("td");
      if (m.active) state.appendChild(el("span", "active", "badge active"));
      if (m.serving) state.appendChild(el("span", "serving", "badge serving"));
      tr.appendChild(state);
      const score = (s) => (typeof s === "number" ? s.toFixed(4) : "-");
      tr.appendChild(el("td", score(metrics.holdout_score)));
      tr.appendChild(el("td", score(metrics.active_model_holdout_score)));
      const stations = training.stations ? Object.entries(training.stations).map(([k, v]) => `${k}: ${v}`).join(", ") : "";
      const dates = training.first_date ? ` ${training.first_date} to ${training.last_date}` : "";
      const holdout = metrics.holdout_routes !== undefined ? `, ${metrics.holdout_routes} held out` : "";
      tr.appendChild(el("td", `${training.routes === undefined ? "?" : training.routes} routes (${stations})${dates}${holdout}`));
      tr.appendChild(el("td", m.job_id || "-"));
      const action = el("td");
      if (!m.active) {
        const button = el("button", "Activate", "activate");
        button.type = "button";
        button.addEventListener("click", guarded(async () => {
          await api("POST", `/models/${m.version}/activate`);
          showStatus(`model ${m.version} is active`, "info");
          await loadModels();
        }));
        action.appendChild(button);
      }
      tr.appendChild(action);
      body.appendChild(tr);
    }
  }

  // ---- training ----

  let polling = null;

  function intOf(id) {
    const value = $(id).value;
    return value === "" ? null : Number(value);
  }

  async function startTraining(event) {
    event.preventDefault();
    const stations = [...document.querySelectorAll(".t-station")].filter((b) => b.checked).map((b) => b.value);
    const request = {
      stations: stations.length ? stations : null,
      from_date: $("t-from").value || null,
      to_date: $("t-to").value || null,
      holdout_fraction: Number($("t-holdout").value),
      activate: $("t-activate").value,
      seed: intOf("t-seed"),
      params: {
        stage1_epochs: intOf("t-epochs1"),
        stage2_epochs: intOf("t-epochs2"),
        budget: { iterations: intOf("t-iterations") },
      },
    };
    if (!$("t-validation").checked) request.params.validation = null;
    const job = await api("POST", "/train", request);
    watchJob(job.job_id);
  }

  function watchJob(id) {
    $("job").hidden = false;
    $("job-id").textContent = id;
    $("job-cancel").dataset.jobId = id;
    $("job-cancel").disabled = false;
    if (polling) clearTimeout(polling);
    const poll = guarded(async () => {
      const job = await api("GET", `/train/${encodeURIComponent(id)}`);
      showJob(job);
      if (["succeeded", "failed", "cancelled"].includes(job.status)) {
        polling = null;
        $("job-cancel").disabled = true;
        if (job.status === "succeeded") await loadModels();
        return;
      }
      polling = setTimeout(poll, 500);
    });
    poll();
  }

  function showJob(job) {
    const p = job.progress;
    $("job-status").textContent = job.status + (job.cancel_requested && !["cancelled", "failed", "succeeded"].includes(job.status) ? " (cancelling)" : "");
    $("job-phase").textContent = p.phase;
    $("job-epoch").textContent = p.epoch === null ? "-" : p.epoch;
    const bar = $("job-progress");
    bar.max = Math.max(p.total, 1);
    bar.value = job.status === "succeeded" ? bar.max : p.done;
    $("job-count").textContent = `${p.done} / ${p.total}`;
    $("job-eta").textContent = p.eta_s === null ? "-" : `${Math.ceil(p.eta_s)} s`;
    let model = job.model_version === null ? "-" : `version ${job.model_version}`;
    if (job.metrics && job.metrics.activated !== undefined) model += job.metrics.activated ? " (activated)" : " (not activated)";
    if (job.error) model += ` error: ${job.error}`;
    $("job-model").textContent = model;
  }

  async function cancelJob() {
    const id = $("job-cancel").dataset.jobId;
    if (id) await api("DELETE", `/train/${encodeURIComponent(id)}`);
  }

  // ---- start ----

  function start() {
    for (const tab of document.querySelectorAll(".tab")) {
      tab.addEventListener("click", () => showView(tab.dataset.view));
    }
    initMap();
    $("h-list").addEventListener("click", guarded(() => listHistory(false)));
    $("h-more").addEventListener("click", guarded(() => listHistory(true)));
    $("paste-route").addEventListener("click", guarded(routePasted));
    $("show-driven").addEventListener("change", (e) => setDriven(e.target.checked));
    $("method").addEventListener("change", guarded(async () => {
      if (current) await routeAndDraw(current.request, current.actual, current.title);
    }));
    $("train-form").addEventListener("submit", guarded(startTraining));
    $("job-cancel").addEventListener("click", guarded(cancelJob));
    loaders.models = loadModels;
    loaders.training = loadStations;
    guarded(async () => {
      await loadStations();
      await listHistory(false);
      await loadModels();
    })();
  }

  document.addEventListener("DOMContentLoaded", start);
})();
