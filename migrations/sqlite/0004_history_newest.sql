-- GET /history lists routes newest first (date descending, then route id; an undated route,
-- its date read as '', after every dated one): an index in exactly that order, so a page is
-- an index range scan instead of a sort of the whole table.
CREATE INDEX history_routes_newest ON history_routes ((COALESCE(route_date, '')) DESC, route_id);
