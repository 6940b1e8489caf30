// The onboard geographic database: one SQLite file per vehicle holding its saliency map and the
// excluded regions, with R*Tree indexes so spatial questions take logarithmic time. SQLite handles
// never leave this layer. The schema, its invariants and units: db/schema.sql.
#pragma once

#include <sar/geo/parameters.hpp>
#include <sar/geo/geodesy.hpp>
#include <sar/geo/polygon.hpp>

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <tuple>
#include <vector>

struct sqlite3;

namespace sar::db {

/// How hard a commit waits for the disk (PRAGMA synchronous, with journal_mode = WAL).
enum class Synchronous {
  /// Commit returns once the WAL holds the frame: a crash of the process loses nothing committed;
  /// a power cut can lose the frames committed since the last checkpoint (never corrupts).
  normal,
  /// Also fsync the WAL at every commit: a power cut loses nothing committed, at a disk flush
  /// per frame.
  full,
};

struct OpenOptions {
  Synchronous synchronous = Synchronous::normal;
  /// Checkpoint the WAL from a background connection every checkpoint_interval_ms instead of
  /// inside a frame's commit, so no frame pays for copying the WAL into the database (p99).
  bool background_checkpoint = true;
  int checkpoint_interval_ms = 500;
  /// Page cache of the connection. Small on purpose: when a B-tree split reorders its new pages,
  /// SQLite renumbers one through the pending-byte page (page 2^30 / page size + 1), which leaves
  /// the cache's highest key far beyond the file; the next commit's truncate then walks every
  /// bucket of the cache's hash table. With 64 MiB that walk cost 1-4 ms in one frame of ~50
  /// (p99 1.4-3.2 ms at 10^6 locations); with 4 MiB it is tens of us, and the pages that no
  /// longer fit come from the OS page cache (`sar bench db --cache-mib`).
  int cache_mib = 4;
  int page_size_bytes = 1024;  ///< for new files only
  int busy_timeout_ms = 5000;  ///< how long a reader or writer waits for the other's lock
  bool read_only = false;
};

/// Where a location stands: seen too briefly yet, a body, or not one.
enum class LocationStatus { candidate, confirmed, rejected };

/// The one text form, in the database's `status` column and in every exported file.
[[nodiscard]] const char* to_text(LocationStatus status);
/// The status a text names; empty for any other text (a tampered file).
[[nodiscard]] std::optional<LocationStatus> status_from_text(std::string_view text);

struct Location;

/// The saliency map's rule (the paper: observations within 3 m are one location; a body when
/// p_body > 0.5 after at least 5 s in view). Declared once: saliency_rule_parameters() gives each
/// key's unit, range and meaning to every parser, `--help` and the docs.
struct SaliencyRule {
  double merge_radius_m = 3.0;     ///< observations (and the vehicles' locations) closer are one location
  double min_observation_s = 5.0;  ///< t_frame a location needs before it can be confirmed
  double p_body_threshold = 0.5;   ///< confirmed when t_body / t_frame exceeds this
  /// Locations seen at different times (by two vehicles, or on two passes) this close are one
  /// body: each receiver has its own bias, drifting (1.6 m a side, 600 s by default in sim/), so
  /// two vehicles' fixes on one body differ by more than merge_radius_m in four cases of ten, and
  /// by more than 6 m in three of a hundred.
  double revisit_merge_radius_m = 6.0;
  /// candidate until seen long enough; then confirmed or rejected by p_body.
  [[nodiscard]] LocationStatus status(double t_frame_s, double t_body_s) const;
  /// A location's: candidate until seen long enough; confirmed when its times pass the rule, or
  /// when one of its looks passed it alone (Location::look_t_frame_s); else rejected.
  [[nodiscard]] LocationStatus status(const Location& location) const;
};

[[nodiscard]] const std::vector<geo::Parameter<SaliencyRule>>& saliency_rule_parameters();

/// Where a location in view earns T_frame: the frame inset by half the colour window (0.7 body
/// lengths: a body there can be classified whole) and by the expected position error. Declared
/// here, below the detector that applies it (detection::observed_footprint) and its plugin.
struct FrameInset {
  static constexpr double kHalfWindowBodyLengths = 0.7;  ///< ClassifierConfig::window_height_share 1.4 / 2
  static constexpr double kDefaultBodyLength_m = 1.8;
  static constexpr double kDefaultMargin_m = 2.0;
  [[nodiscard]] static constexpr double inset_m(double body_length_m = kDefaultBodyLength_m,
                                                double margin_m = kDefaultMargin_m) {
    return kHalfWindowBodyLengths * body_length_m + margin_m;
  }
};

/// 95 % error ellipse of a location's observations.
struct ErrorEllipse {
  double semi_major_m = 0, semi_minor_m = 0;
  double major_azimuth_deg = 0;  ///< direction of the major axis, clockwise from north, [0, 180)
};

/// One row of `locations`.
struct Location {
  std::int64_t id = 0;
  double north_m = 0, east_m = 0;
  double lat_deg = 0, lon_deg = 0;
  int n_obs = 0;
  double t_frame_s = 0, t_body_s = 0;
  double first_seen_s = 0, last_seen_s = 0;
  LocationStatus status = LocationStatus::candidate;
  double m2_nn = 0, m2_ne = 0, m2_ee = 0;  ///< Welford sums (m^2)
  /// False when no observation came with a colour frame: T_body is thermal evidence alone.
  bool colour_checked = true;
  /// The latest look (a stretch in view with no gap longer than the map's look gap): its times
  /// and when it was last in view. A body one look confirmed (and the vehicle announced) stays
  /// confirmed when the rest of that look or another pass sees it at the frame's edge, blurred or
  /// beside a warm patch that takes its observations: that adds frames in view, no evidence
  /// against it.
  double look_t_frame_s = 0, look_t_body_s = 0, look_last_s = 0;
  bool look_confirmed = false;  ///< one of its looks passed the rule alone, at some frame

  /// The location's box in the R*Tree (local metres). The mean always lies inside it; it is
  /// written kIndexSlack_m around the mean and rewritten only when the mean leaves it.
  struct IndexBox {
    double min_north_m, max_north_m, min_east_m, max_east_m;
    [[nodiscard]] bool contains(double north_m, double east_m) const {
      return north_m >= min_north_m && north_m <= max_north_m && east_m >= min_east_m && east_m <= max_east_m;
    }
  };
  static constexpr double kIndexSlack_m = 0.5;
  std::optional<IndexBox> index_box;  ///< as read from the index (empty: not read)

  [[nodiscard]] double p_body() const { return t_frame_s > 0 ? t_body_s / t_frame_s : 0.0; }
  /// Sample covariance of the observations (north, east), m^2; zero below two observations.
  [[nodiscard]] Eigen::Matrix2d covariance() const;
  [[nodiscard]] ErrorEllipse error_ellipse_95() const;
  /// Adds one observation to the running mean and covariance (Welford).
  void add_observation(double north_m, double east_m);
  /// Credits a frame at t_s in which the location was in view: dt_s of T_frame, to the latest
  /// look, or to a new one when it was out of view for more than look_gap_s (or the clock went
  /// back: another flight).
  void credit_frame(double t_s, double dt_s, double look_gap_s);
  /// Credits dt_s of T_body (a frame classified it), to the latest look too; never above T_frame.
  void credit_body(double dt_s);
  /// Re-derives the status by `rule`, remembering a look that passed it alone.
  void judge(const SaliencyRule& rule);
};

/// A body another vehicle of the fleet confirmed (table peer_bodies).
struct PeerBody {
  std::string vehicle_id;
  std::int64_t location_id = 0;  ///< in that vehicle's map
  double north_m = 0, east_m = 0, t_s = 0, p_body = 0;
};

/// An observation classified as a body, with its frame's time credit (what merge_maps reads of
/// observations): the unit in which a map is copied to another process (sar::fleet).
struct BodyObservation {
  std::int64_t id = 0, location_id = 0, frame_id = 0;
  double t_s = 0, frame_dt_s = 0;
  double north_m = 0, east_m = 0;
};

class Database {
 public:
  static constexpr int kSchemaVersion = 6;

  /// Opens a map file, creating it with `origin` when absent and migrating an older schema
  /// forward. sar::InputError (file untouched) for a file that is not SQLite or whose schema is
  /// newer than this program.
  [[nodiscard]] static Database open(const std::filesystem::path& file, const geo::Geodetic& origin,
                                     OpenOptions options = {});
  /// Opens an existing map (sar::InputError when missing).
  [[nodiscard]] static Database open_existing(const std::filesystem::path& file, OpenOptions options = {});
  /// Creates a map at an older schema version (for migration tests and tools).
  static void create_at_version(const std::filesystem::path& file, const geo::Geodetic& origin, int version);

  Database(Database&&) noexcept;
  Database& operator=(Database&&) noexcept;
  ~Database();

  [[nodiscard]] int schema_version() const;
  [[nodiscard]] const geo::LocalFrame& frame() const { return *frame_; }

  /// Page-cache counters of this connection since it opened (for benchmarks).
  struct CacheCounters {
    long hits = 0, misses = 0, writes = 0, spills = 0;
  };
  [[nodiscard]] CacheCounters cache_counters() const;
  [[nodiscard]] const std::filesystem::path& file() const { return file_; }

  /// A write transaction (BEGIN IMMEDIATE); rolled back unless committed.
  class Transaction {
   public:
    explicit Transaction(Database& db);
    Transaction(const Transaction&) = delete;
    ~Transaction();
    void commit();

   private:
    Database* db_;
    bool done_ = false;
  };

  // --- excluded regions -------------------------------------------------------------------
  struct RegionImport {
    int imported = 0;        ///< regions stored
    int already_stored = 0;  ///< regions the map held already, or the file gave twice (same kind, name, geometry)
  };
  /// Imports a polygon file (GeoJSON, KML, .plan: geo/polygon_file.hpp; property `kind`) in one
  /// transaction. Any bad feature -> sar::InputError naming `source`, the feature index and the
  /// reason, and nothing imported. A region the map already holds is not stored again: a flight
  /// that resumes on its onboard map imports the mission's regions once more.
  RegionImport import_excluded_regions(const std::string& geojson_text, const std::string& source);
  RegionImport import_excluded_regions_file(const std::filesystem::path& file);
  /// Whether a local position lies in an excluded region (R*Tree, then the exact polygon).
  [[nodiscard]] bool is_excluded(double north_m, double east_m) const;
  [[nodiscard]] int excluded_region_count() const;
  /// Every stored region's kind, name and GeoJSON geometry (lat/lon), in the order stored.
  [[nodiscard]] std::vector<std::tuple<std::string, std::string, std::string>> excluded_region_rows() const;

  // --- identity ------------------------------------------------------------------------------
  /// Which map this is (map_settings map_uid, 32 hex digits drawn when it was made).
  [[nodiscard]] std::string map_uid() const;
  /// The maps it holds: its own uid, and those of the maps merged into it (merged_from).
  [[nodiscard]] std::vector<std::string> holds_maps() const;
  /// Records that a merged map holds the map `map_uid`, read from `file`.
  void add_merged_from(const std::string& map_uid, const std::string& file);

  // --- flights and frames -------------------------------------------------------------------
  std::int64_t add_flight(const std::string& vehicle_id, const std::string& mission, double started_s);
  std::int64_t add_frame(std::int64_t flight_id, std::int64_t frame_index, double t_s, double dt_s, int candidates,
                         int dropped_excluded);

  // --- locations ----------------------------------------------------------------------------
  /// Locations whose point lies in the box (R*Tree).
  [[nodiscard]] std::vector<Location> locations_in_box(double min_north_m, double max_north_m, double min_east_m,
                                                       double max_east_m) const;
  /// The nearest location within radius_m (inclusive), if any.
  [[nodiscard]] std::optional<Location> nearest_location(double north_m, double east_m, double radius_m) const;
  std::int64_t insert_location(Location location);
  void update_location(const Location& location);
  /// Writes only a location's times, status and look (a frame that saw it and moved nothing).
  void update_location_times(const Location& location);
  /// @param location_n_obs the location's observation count including this one: retention only
  /// needs trimming once it exceeds the bound.
  void insert_observation(std::int64_t location_id, std::int64_t frame_id, double t_s, double north_m,
                          double east_m, bool body, int location_n_obs);
  /// Every location, or only those with `status`.
  [[nodiscard]] std::vector<Location> locations(std::optional<LocationStatus> status = std::nullopt) const;
  [[nodiscard]] std::int64_t count_rows(const std::string& table) const;

  // --- copies of another map (the ground station's copy of each vehicle's, sar::fleet) --------
  /// The body observations with an id above `after_id`, oldest first.
  [[nodiscard]] std::vector<BodyObservation> body_observations_after(std::int64_t after_id) const;
  /// The lowest observation id the map still keeps of a location (bounded retention prunes the
  /// oldest); 0 when it keeps none.
  [[nodiscard]] std::int64_t first_kept_observation_id(std::int64_t location_id) const;
  /// Stores a location under its own id (another map's), replacing the row of that id.
  void store_location_copy(const Location& location);
  /// Stores another map's body observation under its ids (its frame with its time credit), once.
  void store_body_observation_copy(const BodyObservation& observation);
  /// Forgets a location's observations below `first_kept_id` (as the source map pruned them).
  void forget_observations_before(std::int64_t location_id, std::int64_t first_kept_id);

  // --- the fleet's other vehicles ------------------------------------------------------------
  /// A body another vehicle confirmed, kept as that vehicle's (stored again: updated in place).
  void store_peer_body(const PeerBody& body);
  [[nodiscard]] std::vector<PeerBody> peer_bodies() const;

  /// Reads the whole map as a tool would before trusting it: SQLite's quick_check of every page
  /// and index, then every location through the checks reading one makes (sar::InputError naming
  /// the file and what is wrong). Linear in the map's size: for a map opened to be resumed or
  /// copied, not for each frame.
  void verify() const;

  /// Copies the whole WAL into the database and empties it (after bulk loads; blocks writers).
  void checkpoint();

  /// Runs a query returning one integer (tests, tools); sar::RuntimeFault on SQL errors.
  [[nodiscard]] std::int64_t query_int(const std::string& sql) const;
  [[nodiscard]] std::string query_text(const std::string& sql) const;
  /// Seconds of the frames in which any of these locations took an observation classified as a
  /// body, each frame counted once: from the observations kept, so a lower bound when some of
  /// them were pruned.
  [[nodiscard]] double body_time_s(const std::vector<std::int64_t>& location_ids) const;
  /// How two of this map's locations were classified, from their rows and the classified
  /// observations kept (what a ground station's copy holds too): both in one frame (two bodies);
  /// both while both were seen, or unknowable (classified frames pruned where the other was
  /// classified): maybe two; each on looks of its own (one body whose position moved between
  /// them); or one of them never (it says nothing about the other).
  enum class Classified { in_one_frame, maybe_two, on_separate_looks, never_both };
  [[nodiscard]] Classified how_classified(std::int64_t a, std::int64_t b) const;

 private:
  Database(sqlite3* handle, std::filesystem::path file);
  void close() noexcept;
  void load_origin();
  void load_regions();
  void exec(const std::string& sql) const;
  struct Statements;

  sqlite3* db_ = nullptr;
  std::filesystem::path file_;
  std::unique_ptr<geo::LocalFrame> frame_;
  std::unique_ptr<Statements> stmts_;
  std::map<std::int64_t, geo::MultiPolygon> regions_;  ///< exact shapes by region id (local metres)
  struct Checkpointer;
  std::unique_ptr<Checkpointer> checkpointer_;
  int observations_per_location_ = 200;
};

/// Merges several vehicles' maps into `output` (created with the first input's origin): locations
/// within rule.merge_radius_m are one body, and a location joins a body from as far as
/// rule.revisit_merge_radius_m when no location of its own map in that body was seen at the same
/// time, or when those that were were classified on looks of their own (Database::how_classified;
/// the GPS bias differs between vehicles and drifts between passes); beyond merge_radius_m a look
/// joins a body of its own verdict first. t_frame and t_body summed over the maps and over separate
/// stretches of time, but two locations of one map in view over the same stretch (a body the
/// online merge split in two) count their shared frames once (the longer times stand); the
/// position and scatter are those of the parts classified and not rejected (else of the parts
/// classified, else of all), combined by observation count; status re-derived; colour-checked
/// when any of the merged locations was. Excluded regions are copied.
/// @return locations written.
int merge_maps(const std::vector<std::filesystem::path>& inputs, const std::filesystem::path& output,
               const SaliencyRule& rule);

}  // namespace sar::db
