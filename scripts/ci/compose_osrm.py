#!/usr/bin/env python3
"""Check compose.yaml's road-routing engine wiring without a container runtime.

CI cannot run `docker compose` here (no daemon), so a broken OSRM service would show only on
a deployment. This reads the file as compose does (YAML, anchors and merge keys) and checks,
in a fraction of a second:

- the file parses and has services;
- a service `osrm` runs the upstream `osrm/osrm-backend` image pinned by tag (not `latest`,
  or a digest), `osrm-routed` with `--algorithm mld` on a graph under /data;
- a preparation service in a `profiles` entry (so `up` does not run it) uses the same image
  and runs osrm-extract, osrm-partition and osrm-customize on that graph;
- every routelore replica (a service of the `routelore` image; at least two) has
  `ROUTELORE_OSRM_URL` = http://osrm:<osrm-routed's port>, and table/viaroute limits no
  larger than osrm-routed's own (OSRM's defaults, 100 and 500, where a side sets none).

  python3 scripts/ci/compose_osrm.py              # check the repository's compose.yaml
  python3 scripts/ci/compose_osrm.py --self-test  # the check catches each broken wiring

Needs PyYAML (Debian's python3-yaml). Exit status 1 names each problem.
"""

from __future__ import annotations

import copy
import re
import sys
from pathlib import Path

try:
    import yaml
except ImportError:  # pragma: no cover - says what to install instead of a traceback
    print("compose_osrm: needs PyYAML (apt-get install python3-yaml)", file=sys.stderr)
    sys.exit(1)

UPSTREAM = "osrm/osrm-backend"
# osrm-routed's defaults, and the client's (docs/road-networks.md, "Settings").
DEFAULTS = {"port": 5000, "max-table-size": 100, "max-viaroute-size": 500}
CLIENT_LIMITS = {
    "ROUTELORE_OSRM_MAX_TABLE_SIZE": "max-table-size",
    "ROUTELORE_OSRM_MAX_VIAROUTE_SIZE": "max-viaroute-size",
}


def words(command) -> list[str]:
    """A service's command as words (compose takes a list or a shell-style string)."""
    if isinstance(command, list):
        return [str(w) for w in command]
    return str(command or "").split()


def option(args: list[str], long: str, short: str | None = None) -> str | None:
    for i, word in enumerate(args):
        if word in (f"--{long}", f"-{short}" if short else None) and i + 1 < len(args):
            return args[i + 1]
        if word.startswith(f"--{long}="):
            return word.split("=", 1)[1]
    return None


def environment(service: dict) -> dict[str, str]:
    env = service.get("environment") or {}
    if isinstance(env, list):
        env = dict(item.split("=", 1) if "=" in item else (item, "") for item in env)
    return {str(k): str(v) for k, v in env.items()}


def pinned(image: str) -> str | None:
    """Why `image` is not the upstream image pinned by tag (None: it is)."""
    name, _, tag = image.partition(":")
    if "@sha256:" in image:
        name = image.split("@", 1)[0].split(":", 1)[0]
        return None if name == UPSTREAM else f"image `{image}` is not {UPSTREAM}"
    if name != UPSTREAM:
        return f"image `{image}` is not {UPSTREAM}"
    if not tag or tag == "latest":
        return f"image `{image}` is not pinned by a tag"
    return None


def problems(doc) -> list[str]:
    if not isinstance(doc, dict) or not isinstance(doc.get("services"), dict):
        return ["compose.yaml has no services"]
    services = doc["services"]
    osrm = services.get("osrm")
    if not isinstance(osrm, dict):
        return ["no `osrm` service"]
    found = []
    image = str(osrm.get("image", ""))
    if why := pinned(image):
        found.append(f"osrm: {why}")
    args = words(osrm.get("command"))
    if "osrm-routed" not in args:
        found.append("osrm: its command does not run osrm-routed")
    if (option(args, "algorithm", "a") or "").lower() != "mld":
        found.append("osrm: osrm-routed does not run --algorithm mld (the graph is partitioned, not contracted)")
    graphs = [w for w in args if w.endswith(".osrm")]
    graph = graphs[-1] if graphs else None
    if not graph or not graph.startswith("/data/"):
        found.append("osrm: osrm-routed serves no graph under /data")
    served = {k: int(option(args, k, "p" if k == "port" else None) or v) for k, v in DEFAULTS.items()}

    prepare = [
        (name, s) for name, s in services.items()
        if isinstance(s, dict) and s.get("profiles") and "osrm-extract" in " ".join(words(s.get("command")))
    ]
    if not prepare:
        found.append("no preparation service (osrm-extract in a service with `profiles`)")
    for name, service in prepare:
        text = " ".join(words(service.get("command")))
        if service.get("image") != image:
            found.append(f"{name}: image `{service.get('image')}` differs from osrm's `{image}`")
        for step in ("osrm-extract", "osrm-partition", "osrm-customize"):
            if step not in text:
                found.append(f"{name}: does not run {step}")
        if graph and graph not in text:
            found.append(f"{name}: does not prepare {graph}, the graph osrm serves")

    replicas = {
        name: s for name, s in services.items()
        if isinstance(s, dict) and str(s.get("image", "")).split(":")[0] == "routelore"
    }
    if len(replicas) < 2:
        found.append(f"{len(replicas)} routelore replicas (services of the routelore image), not two")
    want = f"http://osrm:{served['port']}"
    for name, service in sorted(replicas.items()):
        env = environment(service)
        url = env.get("ROUTELORE_OSRM_URL")
        if url is None:
            found.append(f"{name}: no ROUTELORE_OSRM_URL")
        elif url.rstrip("/") != want:
            found.append(f"{name}: ROUTELORE_OSRM_URL `{url}` is not {want}")
        for variable, limit in CLIENT_LIMITS.items():
            value = env.get(variable, str(DEFAULTS[limit]))
            if not re.fullmatch(r"[0-9]+", value) or int(value) > served[limit]:
                found.append(f"{name}: {variable} `{value}` is above osrm-routed's --{limit} {served[limit]}")
    return found


def self_test() -> None:
    root = Path(__file__).resolve().parents[2]
    good = yaml.safe_load((root / "compose.yaml").read_text(encoding="utf-8"))
    assert problems(good) == [], problems(good)

    def broken(change, needle):
        doc = copy.deepcopy(good)
        change(doc)
        found = problems(doc)
        assert any(needle in p for p in found), (needle, found)

    s = lambda doc: doc["services"]  # noqa: E731
    broken(lambda d: s(d).pop("osrm"), "no `osrm` service")
    broken(lambda d: s(d)["osrm"].update(image="osrm/osrm-backend:latest"), "not pinned")
    broken(lambda d: s(d)["osrm"].update(image="osrm/osrm-backend"), "not pinned")
    broken(lambda d: s(d)["osrm"].update(image="example/osrm:v1"), "is not osrm/osrm-backend")
    broken(lambda d: s(d)["osrm"].update(command=["osrm-routed", "/data/region.osrm"]), "mld")
    broken(lambda d: s(d)["osrm-prepare"].update(image="osrm/osrm-backend:v5.26.0"), "differs")
    broken(lambda d: s(d)["osrm-prepare"].update(command="osrm-extract /data/other.osm.pbf"), "osrm-partition")
    broken(lambda d: s(d)["osrm-prepare"].pop("profiles"), "no preparation service")
    broken(lambda d: s(d)["routelore-b"]["environment"].pop("ROUTELORE_OSRM_URL"), "routelore-b: no ROUTELORE_OSRM_URL")
    broken(lambda d: s(d)["routelore-a"]["environment"].update(ROUTELORE_OSRM_URL="http://localhost:5000"), "routelore-a: ROUTELORE_OSRM_URL")
    broken(lambda d: s(d)["routelore-a"]["environment"].update(ROUTELORE_OSRM_MAX_TABLE_SIZE="1000"), "--max-table-size 100")
    broken(lambda d: s(d).pop("routelore-b"), "not two")
    broken(lambda d: d.pop("services"), "no services")
    # The list form of `environment` is read too.
    doc = copy.deepcopy(good)
    env = s(doc)["routelore-a"]["environment"]
    s(doc)["routelore-a"]["environment"] = [f"{k}={v}" for k, v in env.items()]
    assert problems(doc) == [], problems(doc)
    print("compose_osrm self-test passed")


def main() -> int:
    if sys.argv[1:] == ["--self-test"]:
        self_test()
        return 0
    path = Path(__file__).resolve().parents[2] / "compose.yaml"
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as err:
        print(f"compose_osrm: compose.yaml does not parse: {err}", file=sys.stderr)
        return 1
    found = problems(doc)
    for line in found:
        print(f"compose_osrm: {line}", file=sys.stderr)
    if found:
        return 1
    print(f"compose_osrm: osrm ({doc['services']['osrm']['image']}) and its preparation wired to the replicas")
    return 0


if __name__ == "__main__":
    sys.exit(main())
