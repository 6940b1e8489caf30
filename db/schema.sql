-- sar onboard geographic database: one file per vehicle (the saliency map), or a merged map.
--
-- Versioning: PRAGMA user_version holds the schema version. This file is the list of forward
-- migrations; "-- migration N" starts the statements that take version N-1 to N. A new database
-- runs them all; an older one runs the ones it lacks, each in its own transaction. Never edit a
-- released migration: append a new one.
--
-- Frames and units: positions are WGS84 (lat_deg, lon_deg) and local north/east metres around the
-- map's origin (table map_origin, one row). Times are seconds on the mission clock (t_*_s).
--
-- Tables (current version):
--   map_origin        the local frame's origin: lat_deg, lon_deg, alt_m (WGS84, metres above
--                     the ellipsoid). Exactly one row; north_m/east_m everywhere are relative to it.
--   flights           one row per flight (vehicle_id, mission name, started_s).
--   frames            one row per processed frame: flight_id, frame_index, t_s, dt_s (the time
--                     credited to locations in view), candidates (observations written by this
--                     frame), dropped_excluded (candidates inside excluded regions). Invariant:
--                     candidates = number of observations with this frame_id (a frame is whole).
--   excluded_regions  polygons in which no location may exist: kind (water | building | road |
--                     no_fly | custom), name, geojson (the Polygon or MultiPolygon, lat/lon, holes
--                     allowed), area_m2 (ellipsoidal area on the local plane).
--   excluded_regions_rtree  R*Tree of the regions' bounding boxes in local metres (id = region id).
--   locations         salient points: north_m/east_m and lat_deg/lon_deg (running mean of the
--                     observations), n_obs, t_frame_s (time in the camera footprint), t_body_s
--                     (time classified as a body), first_seen_s, last_seen_s, status (candidate |
--                     confirmed | rejected, derived from t_frame_s and p_body = t_body_s/t_frame_s,
--                     or from one look alone), m2_nn/m2_ne/m2_ee (Welford sums of squared
--                     deviations, m^2: the position covariance is m2 / (n_obs - 1)),
--                     colour_checked, look_t_frame_s/look_t_body_s/look_last_s (the latest look:
--                     a stretch in view without a gap longer than the map's look gap) and
--                     look_confirmed (an earlier look passed the rule alone). Invariants:
--                     n_obs >= 1, 0 <= t_body_s <= t_frame_s, first_seen_s <= last_seen_s,
--                     0 <= look_t_body_s <= look_t_frame_s <= t_frame_s.
--   locations_rtree   R*Tree of location boxes in local metres (id = location id). Invariant:
--                     the location's mean (north_m, east_m) lies inside its box; the box is
--                     written 0.5 m around the mean and rewritten only when the mean leaves it
--                     (older files hold points, min = max, which keep the invariant).
--                     colour_checked: 1 when a colour check was made on the location (the
--                     classifier's verdict is its T_body), 0 when every observation came from a
--                     thermal-only frame (T_body is then thermal evidence: docs/detection-config.md).
--   observations      geolocated candidates as seen: location_id, frame_id, t_s, north_m,
--                     east_m, body (1 when the colour classifier said body). Bounded retention:
--                     at most map_settings.observations_per_location + 31 rows per location
--                     (trimmed every 32nd observation, oldest first); the location's running
--                     statistics keep everything.
--   map_settings      key/value settings stored with the map: observations_per_location, and
--                     map_uid (32 hex digits drawn when the map was made: which map this is).
--   merged_from       the map_uids of the maps a merged map holds (one row each, with the file
--                     it was read from): merging maps that hold one map twice is refused.
--   peer_bodies       bodies other vehicles of the fleet confirmed: vehicle_id, location_id (in
--                     that vehicle's map), north_m, east_m, t_s, p_body; one row per body.

-- migration 1
CREATE TABLE map_origin (
  id INTEGER PRIMARY KEY CHECK (id = 1),
  lat_deg REAL NOT NULL, lon_deg REAL NOT NULL, alt_m REAL NOT NULL
);
CREATE TABLE flights (
  id INTEGER PRIMARY KEY,
  vehicle_id TEXT NOT NULL,
  mission TEXT NOT NULL DEFAULT '',
  started_s REAL NOT NULL DEFAULT 0
);
CREATE TABLE frames (
  id INTEGER PRIMARY KEY,
  flight_id INTEGER NOT NULL REFERENCES flights(id),
  frame_index INTEGER NOT NULL,
  t_s REAL NOT NULL,
  dt_s REAL NOT NULL,
  candidates INTEGER NOT NULL,
  dropped_excluded INTEGER NOT NULL
);
CREATE TABLE excluded_regions (
  id INTEGER PRIMARY KEY,
  kind TEXT NOT NULL CHECK (kind IN ('water', 'building', 'road', 'no_fly', 'custom')),
  name TEXT NOT NULL DEFAULT '',
  geojson TEXT NOT NULL,
  area_m2 REAL NOT NULL
);
CREATE VIRTUAL TABLE excluded_regions_rtree USING rtree(id, min_north_m, max_north_m, min_east_m, max_east_m);
CREATE TABLE locations (
  id INTEGER PRIMARY KEY,
  north_m REAL NOT NULL, east_m REAL NOT NULL,
  lat_deg REAL NOT NULL, lon_deg REAL NOT NULL,
  n_obs INTEGER NOT NULL CHECK (n_obs >= 1),
  t_frame_s REAL NOT NULL, t_body_s REAL NOT NULL CHECK (t_body_s >= 0),
  first_seen_s REAL NOT NULL, last_seen_s REAL NOT NULL,
  status TEXT NOT NULL CHECK (status IN ('candidate', 'confirmed', 'rejected'))
);
CREATE VIRTUAL TABLE locations_rtree USING rtree(id, min_north_m, max_north_m, min_east_m, max_east_m);
CREATE TABLE observations (
  id INTEGER PRIMARY KEY,
  location_id INTEGER NOT NULL REFERENCES locations(id),
  frame_id INTEGER NOT NULL REFERENCES frames(id),
  t_s REAL NOT NULL,
  north_m REAL NOT NULL, east_m REAL NOT NULL,
  body INTEGER NOT NULL CHECK (body IN (0, 1))
);
CREATE INDEX observations_by_frame ON observations(frame_id);

-- migration 2
-- Position covariance per location (Welford sums) and bounded observation retention.
ALTER TABLE locations ADD COLUMN m2_nn REAL NOT NULL DEFAULT 0;
ALTER TABLE locations ADD COLUMN m2_ne REAL NOT NULL DEFAULT 0;
ALTER TABLE locations ADD COLUMN m2_ee REAL NOT NULL DEFAULT 0;
CREATE INDEX observations_by_location ON observations(location_id, id);
CREATE TABLE map_settings (key TEXT PRIMARY KEY, value TEXT NOT NULL);
INSERT INTO map_settings VALUES ('observations_per_location', '200');

-- migration 3
-- Thermal-only flights: whether a location's T_body comes from the colour classifier.
ALTER TABLE locations ADD COLUMN colour_checked INTEGER NOT NULL DEFAULT 1 CHECK (colour_checked IN (0, 1));

-- migration 4
-- The fleet (docs/fleet.md): bodies another vehicle confirmed, kept as that vehicle's. Neither the
-- saliency map nor the merge reads them: each body is counted in the map of the vehicle that saw it.
CREATE TABLE peer_bodies (
  vehicle_id TEXT NOT NULL,
  location_id INTEGER NOT NULL,
  north_m REAL NOT NULL, east_m REAL NOT NULL,
  t_s REAL NOT NULL,
  p_body REAL NOT NULL CHECK (p_body >= 0 AND p_body <= 1),
  PRIMARY KEY (vehicle_id, location_id)
);

-- migration 5
-- Per-look evidence (docs/detection-config.md): the latest look's times and when it was last in
-- view, and whether an earlier look passed the rule alone. A map of an older version has no looks
-- kept: its locations stand by their whole times, as they did.
ALTER TABLE locations ADD COLUMN look_t_frame_s REAL NOT NULL DEFAULT 0 CHECK (look_t_frame_s >= 0);
ALTER TABLE locations ADD COLUMN look_t_body_s REAL NOT NULL DEFAULT 0 CHECK (look_t_body_s >= 0);
ALTER TABLE locations ADD COLUMN look_last_s REAL NOT NULL DEFAULT 0;
ALTER TABLE locations ADD COLUMN look_confirmed INTEGER NOT NULL DEFAULT 0 CHECK (look_confirmed IN (0, 1));

-- migration 6
-- Which map this is, and which maps a merged map holds: a merged map merged again with one of
-- its inputs would count that input's time twice (db merge refuses it). A map of an older version
-- draws its identity when it is migrated.
INSERT INTO map_settings VALUES ('map_uid', lower(hex(randomblob(16))));
CREATE TABLE merged_from (map_uid TEXT PRIMARY KEY, file TEXT NOT NULL DEFAULT '');
