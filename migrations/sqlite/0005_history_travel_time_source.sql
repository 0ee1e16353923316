-- Where a stored route's travel times came from: 'request' (its upload's own), 'osrm' (the
-- road-routing engine's, fetched at upload), NULL (none: training times it by great-circle
-- distance). Every matrix stored before this column came with its upload.
ALTER TABLE history_routes ADD COLUMN travel_time_source TEXT;
UPDATE history_routes SET travel_time_source = 'request' WHERE has_travel_times;
