#!/usr/bin/env python3
"""Writes a synthetic street grid as OSM XML for the OSRM tests (docs/road-networks.md).

The grid: COLS x ROWS intersections 100 m apart around GRID_ORIGIN, a street (west-east way)
per row and an avenue (south-north way) per column, all `highway=residential`, with

- street ONEWAY_ROW one-way eastbound and avenue ONEWAY_COL one-way northbound, so the
  matrix is asymmetric between stops on them;
- a river between rows RIVER_BELOW and RIVER_BELOW + 1 that the avenues do not cross,
  except avenue BRIDGE_COL (the segment across is tagged `bridge=yes`);
- an island road ISLAND_OFFSET_M east of the grid, joined to nothing, so a stop on it has
  no route to or from any other (OSRM answers `null`).

The constants are the tests' contract: tests/api/helpers/road_grid.rs places stops with
the same numbers. Usage: osm_grid.py OUT.osm
"""

import math
import sys

GRID_ORIGIN = (34.05, -118.25)  # lat, lon of intersection (col 0, row 0): the south-west corner
COLS = 20
ROWS = 20
SPACING_M = 100.0
ONEWAY_ROW = 5
ONEWAY_COL = 3
RIVER_BELOW = 9
BRIDGE_COL = 15
ISLAND_OFFSET_M = 3000.0

M_PER_DEG_LAT = 111_320.0


def lat_lon(x_m, y_m):
    """The position x_m east and y_m north of GRID_ORIGIN (flat-earth, fine at 3 km)."""
    lat0, lon0 = GRID_ORIGIN
    lat = lat0 + y_m / M_PER_DEG_LAT
    lon = lon0 + x_m / (M_PER_DEG_LAT * math.cos(math.radians(lat0)))
    return lat, lon


def grid_xml():
    nodes = []  # (id, lat, lon)
    ways = []  # (id, [node ids], {tag: value})

    def node_id(col, row):
        return 1 + row * COLS + col

    for row in range(ROWS):
        for col in range(COLS):
            lat, lon = lat_lon(col * SPACING_M, row * SPACING_M)
            nodes.append((node_id(col, row), lat, lon))

    way_id = 1
    for row in range(ROWS):
        tags = {"highway": "residential", "name": f"Street {row}"}
        if row == ONEWAY_ROW:
            tags["oneway"] = "yes"
        ways.append((way_id, [node_id(c, row) for c in range(COLS)], tags))
        way_id += 1
    for col in range(COLS):
        name = f"Avenue {col}"
        base = {"highway": "residential", "name": name}
        if col == ONEWAY_COL:
            base["oneway"] = "yes"  # node order is south to north: northbound only
        south = [node_id(col, r) for r in range(RIVER_BELOW + 1)]
        north = [node_id(col, r) for r in range(RIVER_BELOW + 1, ROWS)]
        ways.append((way_id, south, dict(base)))
        way_id += 1
        ways.append((way_id, north, dict(base)))
        way_id += 1
        if col == BRIDGE_COL:
            crossing = [node_id(col, RIVER_BELOW), node_id(col, RIVER_BELOW + 1)]
            ways.append((way_id, crossing, dict(base, bridge="yes", layer="1")))
            way_id += 1

    # The river itself (not routable by car; drawn by any OSM viewer).
    river_y = (RIVER_BELOW + 0.5) * SPACING_M
    river_nodes = []
    next_node = 1 + ROWS * COLS
    for x in (-SPACING_M, COLS * SPACING_M):
        lat, lon = lat_lon(x, river_y)
        nodes.append((next_node, lat, lon))
        river_nodes.append(next_node)
        next_node += 1
    ways.append((way_id, river_nodes, {"waterway": "river", "name": "River"}))
    way_id += 1

    island = []
    island_x = (COLS - 1) * SPACING_M + ISLAND_OFFSET_M
    for k in range(3):
        lat, lon = lat_lon(island_x + k * SPACING_M, 0.0)
        nodes.append((next_node, lat, lon))
        island.append(next_node)
        next_node += 1
    ways.append((way_id, island, {"highway": "residential", "name": "Island Road"}))

    out = ['<?xml version="1.0" encoding="UTF-8"?>', '<osm version="0.6" generator="osm_grid.py">']
    for nid, lat, lon in nodes:
        out.append(f'  <node id="{nid}" version="1" lat="{lat:.7f}" lon="{lon:.7f}"/>')
    for wid, refs, tags in ways:
        out.append(f'  <way id="{wid}" version="1">')
        out.extend(f'    <nd ref="{r}"/>' for r in refs)
        out.extend(f'    <tag k="{k}" v="{v}"/>' for k, v in tags.items())
        out.append("  </way>")
    out.append("</osm>")
    return "\n".join(out) + "\n"


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    with open(sys.argv[1], "w", encoding="utf-8") as f:
        f.write(grid_xml())


if __name__ == "__main__":
    main()
