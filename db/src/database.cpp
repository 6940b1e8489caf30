// The onboard database: opening, migrations, excluded regions and locations.
#include <sar/db/database.hpp>
#include <sar/geo/error.hpp>
#include <sar/geo/numbers.hpp>
#include <sar/geo/geojson.hpp>
#include <sar/geo/polygon_file.hpp>

#include "schema.hpp"
#include "statement.hpp"

#include <nlohmann/json.hpp>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <limits>
#include <map>
#include <cmath>
#include <fstream>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <regex>
#include <set>
#include <thread>
#include <sstream>

namespace sar::db {

constexpr int kTrimEvery = 32;
// The most WAL the background checkpoints let a writer keep before they start it over: seconds of
// frames at 25 Hz (about 10 KB each), and a bound on the file beside the map.
constexpr std::int64_t kWalRestartBytes = 4 << 20;

std::vector<std::string> migrations() {
  const std::string text = schema_sql();
  static const std::regex marker(R"(-- migration (\d+)\n)");
  std::vector<std::string> out;
  auto it = std::sregex_iterator(text.begin(), text.end(), marker);
  std::vector<std::pair<int, std::size_t>> starts;
  for (; it != std::sregex_iterator(); ++it)
    starts.emplace_back(std::stoi((*it)[1]), static_cast<std::size_t>(it->position() + it->length()));
  for (std::size_t k = 0; k < starts.size(); ++k) {
    if (starts[k].first != static_cast<int>(k) + 1) throw InternalError("schema.sql: migrations out of order");
    const std::size_t end = k + 1 < starts.size() ? text.rfind("-- migration", starts[k + 1].second - 1) : text.size();
    out.push_back(text.substr(starts[k].second, end - starts[k].second));
  }
  return out;
}

const char* to_text(LocationStatus status) {
  switch (status) {
    case LocationStatus::candidate: return "candidate";
    case LocationStatus::confirmed: return "confirmed";
    case LocationStatus::rejected: return "rejected";
  }
  return "unknown";
}

std::optional<LocationStatus> status_from_text(std::string_view text) {
  for (const LocationStatus s : {LocationStatus::candidate, LocationStatus::confirmed, LocationStatus::rejected})
    if (text == to_text(s)) return s;
  return std::nullopt;
}

const std::vector<geo::Parameter<SaliencyRule>>& saliency_rule_parameters() {
  using R = SaliencyRule;
  static const std::vector<geo::Parameter<R>> table = {
      {"merge_radius_m", "m", 0.1, 50.0, "observations closer than this are one location (and the vehicles' maps merge by it)",
       &R::merge_radius_m},
      {"min_observation_s", "s", 0.0, 600.0, "time in view before a location can be confirmed (the scan plan guarantees it)",
       &R::min_observation_s},
      {"p_body_threshold", "1", 0.0, 1.0, "confirmed when t_body / t_frame exceeds this", &R::p_body_threshold},
      {"revisit_merge_radius_m", "m", 0.1, 50.0,
       "locations seen at different times (another vehicle, another pass) closer than this are one body (the GPS bias "
       "differs between them)",
       &R::revisit_merge_radius_m},
  };
  return table;
}

LocationStatus SaliencyRule::status(double t_frame_s, double t_body_s) const {
  if (t_frame_s <= min_observation_s) return LocationStatus::candidate;
  return t_body_s / t_frame_s > p_body_threshold ? LocationStatus::confirmed : LocationStatus::rejected;
}

LocationStatus SaliencyRule::status(const Location& l) const {
  const LocationStatus overall = status(l.t_frame_s, l.t_body_s);
  if (overall != LocationStatus::rejected) return overall;
  return l.look_confirmed || status(l.look_t_frame_s, l.look_t_body_s) == LocationStatus::confirmed
             ? LocationStatus::confirmed
             : LocationStatus::rejected;
}

Eigen::Matrix2d Location::covariance() const {
  if (n_obs < 2) return Eigen::Matrix2d::Zero();
  Eigen::Matrix2d c;
  c << m2_nn, m2_ne, m2_ne, m2_ee;
  return c / (n_obs - 1);
}

ErrorEllipse Location::error_ellipse_95() const {
  // chi-square with 2 degrees of freedom at 95 %: 5.991.
  constexpr double kChi2_95 = 5.991464547107979;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(covariance());
  ErrorEllipse e;
  const Eigen::Vector2d values = eig.eigenvalues().cwiseMax(0.0);  // ascending
  e.semi_major_m = std::sqrt(kChi2_95 * values(1));
  e.semi_minor_m = std::sqrt(kChi2_95 * values(0));
  const Eigen::Vector2d major = eig.eigenvectors().col(1);  // (north, east)
  double az = std::atan2(major.y(), major.x()) * 180.0 / M_PI;
  az = std::fmod(az + 360.0, 180.0);
  e.major_azimuth_deg = az;
  return e;
}

void Location::credit_frame(double t_s, double dt_s, double look_gap_s) {
  if (look_t_frame_s > 0 && !(t_s >= look_last_s && t_s - look_last_s <= look_gap_s))
    look_t_frame_s = look_t_body_s = 0.0;
  t_frame_s += dt_s;
  look_t_frame_s += dt_s;
  look_last_s = t_s;
}

void Location::credit_body(double dt_s) {
  t_body_s = std::min(t_frame_s, t_body_s + dt_s);
  look_t_body_s = std::min(look_t_frame_s, look_t_body_s + dt_s);
}

void Location::judge(const SaliencyRule& rule) {
  look_confirmed = look_confirmed || rule.status(look_t_frame_s, look_t_body_s) == LocationStatus::confirmed;
  status = rule.status(*this);
}

void Location::add_observation(double north, double east) {
  ++n_obs;
  const double dn = north - north_m, de = east - east_m;
  north_m += dn / n_obs;
  east_m += de / n_obs;
  m2_nn += dn * (north - north_m);
  m2_ee += de * (east - east_m);
  m2_ne += dn * (east - east_m);
}

// A second connection that checkpoints the WAL now and then, so that the frame path never
// copies it. PASSIVE never blocks the writer, but the frames a writer commits while it copies stay
// beyond what it copied, and SQLite starts the WAL over only when a writer begins with all of it
// copied: frames back to back (a replay, a fast simulation) grew it by every write of the flight.
// So once it holds more than kWalRestartBytes, a RESTART checkpoint takes the write lock between
// two frames, copies the few frames since, and the next frame starts the WAL from its beginning.
struct Database::Checkpointer {
  Checkpointer(const std::filesystem::path& file, int interval_ms) {
    auto fail = [&](const std::string& why) {
      const std::string msg = handle ? sqlite3_errmsg(handle) : "out of memory";
      sqlite3_close(handle);
      throw RuntimeFault(file.string() + ": cannot open the checkpoint connection (" + why + ": " + msg +
                         ")");
    };
    if (sqlite3_open_v2(file.c_str(), &handle, SQLITE_OPEN_READWRITE | SQLITE_OPEN_NOMUTEX, nullptr) !=
        SQLITE_OK)
      fail("open");
    // How long a RESTART (and the first read below) waits for the writer's frame to commit.
    sqlite3_busy_timeout(handle, 200);
    // A connection learns the file is in WAL mode when it first reads it: until then a checkpoint
    // is a no-op (log -1), which left every map's pages in its WAL until it closed.
    if (sqlite3_exec(handle, "PRAGMA journal_mode = WAL", nullptr, nullptr, nullptr) != SQLITE_OK)
      fail("journal_mode");
    const std::int64_t frame_bytes = 24 + query_page_size();
    worker = std::thread([this, interval_ms, frame_bytes] {
      std::unique_lock lock(mutex);
      while (!wake.wait_for(lock, std::chrono::milliseconds(interval_ms), [this] { return stop; })) {
        int wal_frames = 0;
        sqlite3_wal_checkpoint_v2(handle, nullptr, SQLITE_CHECKPOINT_PASSIVE, &wal_frames, nullptr);
        if (wal_frames * frame_bytes > kWalRestartBytes) {
          sqlite3_wal_checkpoint_v2(handle, nullptr, SQLITE_CHECKPOINT_RESTART, nullptr, nullptr);
        }
      }
    });
  }
  std::int64_t query_page_size() const {
    sqlite3_stmt* s = nullptr;
    std::int64_t bytes = 4096;
    if (sqlite3_prepare_v2(handle, "PRAGMA page_size", -1, &s, nullptr) == SQLITE_OK &&
        sqlite3_step(s) == SQLITE_ROW)
      bytes = sqlite3_column_int64(s, 0);
    sqlite3_finalize(s);
    return bytes;
  }
  ~Checkpointer() {
    {
      std::lock_guard lock(mutex);
      stop = true;
    }
    wake.notify_all();
    if (worker.joinable()) worker.join();
    sqlite3_close(handle);
  }
  sqlite3* handle = nullptr;
  std::thread worker;
  std::mutex mutex;
  std::condition_variable wake;
  bool stop = false;
};

namespace {

// A location's columns after its id: the order read_location reads and bind_location_columns binds.
constexpr std::array kLocationColumns = {"north_m",      "east_m",         "lat_deg",       "lon_deg",
                                         "n_obs",        "t_frame_s",      "t_body_s",      "first_seen_s",
                                         "last_seen_s",  "status",         "m2_nn",         "m2_ne",
                                         "m2_ee",        "colour_checked", "look_t_frame_s", "look_t_body_s",
                                         "look_last_s",  "look_confirmed"};

std::string joined(const char* after_each) {
  std::string out;
  for (const char* c : kLocationColumns) out += std::string(out.empty() ? "" : ", ") + c + after_each;
  return out;
}
std::string location_columns() { return joined(""); }
std::string location_assignments() { return joined(" = ?"); }
std::string location_placeholders() {
  std::string out;
  for (std::size_t k = 0; k < kLocationColumns.size(); ++k) out += k == 0 ? "?" : ", ?";
  return out;
}

}  // namespace

// Every statement the per-frame path runs, prepared once.
struct Database::Statements {
  explicit Statements(sqlite3* db)
      : in_box(db, "SELECT l.id, " + location_columns() +
                       ", r.min_north_m, r.max_north_m, r.min_east_m, r.max_east_m FROM locations_rtree r JOIN "
                       "locations l ON l.id = r.id WHERE r.min_north_m <= ?1 AND r.max_north_m >= ?2 AND "
                       "r.min_east_m <= ?3 AND r.max_east_m >= ?4 AND l.north_m <= ?1 AND l.north_m >= ?2 AND "
                       "l.east_m <= ?3 AND l.east_m >= ?4"),
        insert_location(db, "INSERT INTO locations (" + location_columns() + ") VALUES (" +
                                location_placeholders() + ")"),
        insert_location_rtree(db, "INSERT INTO locations_rtree VALUES (?, ?, ?, ?, ?)"),
        update_location(db, "UPDATE locations SET " + location_assignments() + " WHERE id = ?"),
        update_location_times(db, "UPDATE locations SET t_frame_s = ?, t_body_s = ?, status = ?, look_t_frame_s = ?, "
                                  "look_t_body_s = ?, look_last_s = ?, look_confirmed = ? WHERE id = ?"),
        update_location_rtree(db,
                              "UPDATE locations_rtree SET min_north_m = ?2, max_north_m = ?3, min_east_m = ?4, "
                              "max_east_m = ?5 WHERE id = ?1"),
        insert_observation(db,
                           "INSERT INTO observations (location_id, frame_id, t_s, north_m, east_m, body) VALUES "
                           "(?, ?, ?, ?, ?, ?)"),
        trim_observations(db,
                          "DELETE FROM observations WHERE location_id = ?1 AND id <= (SELECT id FROM observations "
                          "WHERE location_id = ?1 ORDER BY id DESC LIMIT 1 OFFSET ?2)"),
        insert_frame(db,
                     "INSERT INTO frames (flight_id, frame_index, t_s, dt_s, candidates, dropped_excluded) VALUES "
                     "(?, ?, ?, ?, ?, ?)"),
        regions_near(db,
                     "SELECT id FROM excluded_regions_rtree WHERE min_north_m <= ?1 AND max_north_m >= ?1 AND "
                     "min_east_m <= ?2 AND max_east_m >= ?2") {}
  Statement in_box, insert_location, insert_location_rtree, update_location, update_location_times, update_location_rtree,
      insert_observation, trim_observations, insert_frame, regions_near;
};

namespace {

Location read_location(const Statement& s) {
  Location l;
  l.id = s.i(0);
  l.north_m = s.d(1);
  l.east_m = s.d(2);
  l.lat_deg = s.d(3);
  l.lon_deg = s.d(4);
  l.n_obs = static_cast<int>(s.i(5));
  l.t_frame_s = s.d(6);
  l.t_body_s = s.d(7);
  l.first_seen_s = s.d(8);
  l.last_seen_s = s.d(9);
  const std::string status = s.s(10);
  // What the schema's CHECKs say, again: a tampered file need not have kept them.
  const std::string where = s.file() + ": location " + std::to_string(l.id);
  const auto known = status_from_text(status);
  if (!known) throw InputError(where + ": status '" + status.substr(0, 40) + "' is not candidate, confirmed or rejected");
  l.status = *known;
  if (l.n_obs < 1 || !(l.t_frame_s >= 0) || !(l.t_body_s >= 0) || l.t_body_s > l.t_frame_s + 1e-6)
    throw InputError(where + ": its times or counts break the map's invariants (n_obs >= 1, 0 <= t_body_s <= t_frame_s)");
  if (std::abs(l.lat_deg) > 90 || std::abs(l.lon_deg) > 180)
    throw InputError(where + ": latitude/longitude " + geo::format_number(l.lat_deg) + ", " +
                     geo::format_number(l.lon_deg) + " out of range");
  l.m2_nn = s.d(11);
  l.m2_ne = s.d(12);
  l.m2_ee = s.d(13);
  l.colour_checked = s.flag(14);
  l.look_t_frame_s = s.d(15);
  l.look_t_body_s = s.d(16);
  l.look_last_s = s.d(17);
  l.look_confirmed = s.flag(18);
  if (!(l.look_t_frame_s >= 0 && l.look_t_frame_s <= l.t_frame_s + 1e-6) || !(l.look_t_body_s >= 0) ||
      l.look_t_body_s > l.look_t_frame_s + 1e-6 || !std::isfinite(l.look_last_s))
    throw InputError(where + ": its latest look breaks the map's invariants (0 <= look_t_body_s <= look_t_frame_s <= "
                             "t_frame_s, look_last_s finite)");
  if (s.columns() > 19) l.index_box = Location::IndexBox{s.d(19), s.d(20), s.d(21), s.d(22)};
  return l;
}

sqlite3* open_handle(const std::filesystem::path& file, bool create, bool read_only) {
  sqlite3* h = nullptr;
  const int flags = read_only ? SQLITE_OPEN_READONLY : (SQLITE_OPEN_READWRITE | (create ? SQLITE_OPEN_CREATE : 0));
  if (sqlite3_open_v2(file.c_str(), &h, flags | SQLITE_OPEN_NOMUTEX, nullptr) != SQLITE_OK) {
    const std::string msg = h ? sqlite3_errmsg(h) : "out of memory";
    sqlite3_close(h);
    throw InputError(file.string() + ": cannot open the database (" + msg + ")");
  }
  sqlite3_extended_result_codes(h, 1);
  return h;
}

// A map's identity as migration 6 draws it: 32 lower-case hex digits.
bool is_map_uid(const std::string& uid) {
  return uid.size() == 32 && std::all_of(uid.begin(), uid.end(), [](char c) {
           return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f');
         });
}

int read_user_version(sqlite3* h, const std::filesystem::path& file) {
  sqlite3_stmt* s = nullptr;
  if (sqlite3_prepare_v2(h, "PRAGMA user_version", -1, &s, nullptr) != SQLITE_OK || sqlite3_step(s) != SQLITE_ROW) {
    const std::string msg = sqlite3_errmsg(h);
    sqlite3_finalize(s);
    throw InputError(file.string() + ": not an SQLite database (" + msg + ")");
  }
  const int v = sqlite3_column_int(s, 0);
  sqlite3_finalize(s);
  return v;
}

void exec_on(sqlite3* h, const std::string& sql, const std::string& what) {
  char* err = nullptr;
  if (const int rc = sqlite3_exec(h, sql.c_str(), nullptr, nullptr, &err); rc != SQLITE_OK) {
    const std::string msg = err ? err : sqlite3_errstr(rc);
    sqlite3_free(err);
    const char* file = sqlite3_db_filename(h, "main");
    const std::string where = std::string(file && *file ? file : "map") + ": ";
    // A damaged file is bad input (a clear refusal naming it), not a fault of this program.
    const int code = rc & 0xff;
    if (code == SQLITE_CORRUPT || code == SQLITE_NOTADB || code == SQLITE_FORMAT)
      throw InputError(where + "not a readable map (" + what + ": " + msg + ")");
    throw RuntimeFault(where + "sqlite: " + what + ": " + msg);
  }
}

// Runs migrations [from, to) each in its own transaction, setting user_version as it goes.
void migrate(sqlite3* h, int from, int to, const geo::Geodetic* origin) {
  const auto steps = migrations();
  for (int v = from; v < to; ++v) {
    exec_on(h, "BEGIN IMMEDIATE", "begin migration");
    try {
      exec_on(h, steps[v], "migration " + std::to_string(v + 1));
      if (v == 0 && origin) {
        Statement s(h, "INSERT INTO map_origin VALUES (1, ?, ?, ?)");
        s.bind(origin->lat_deg).bind(origin->lon_deg).bind(origin->alt_m).run();
      }
      exec_on(h, "PRAGMA user_version = " + std::to_string(v + 1), "set user_version");
      exec_on(h, "COMMIT", "commit migration");
    } catch (...) {
      sqlite3_exec(h, "ROLLBACK", nullptr, nullptr, nullptr);
      throw;
    }
  }
}

// A copy of the database in memory (SQLite's backup API), to migrate and read.
sqlite3* copy_to_memory(sqlite3* from, const std::filesystem::path& file) {
  sqlite3* mem = nullptr;
  if (sqlite3_open_v2(":memory:", &mem, SQLITE_OPEN_READWRITE | SQLITE_OPEN_NOMUTEX, nullptr) != SQLITE_OK) {
    sqlite3_close(mem);
    throw InputError(file.string() + ": no memory to migrate a copy of the map");
  }
  sqlite3_backup* b = sqlite3_backup_init(mem, "main", from, "main");
  const int rc = b ? sqlite3_backup_step(b, -1) : sqlite3_errcode(mem);
  if (b) sqlite3_backup_finish(b);
  if (rc != SQLITE_DONE) {
    const std::string msg = sqlite3_errmsg(mem);
    sqlite3_close(mem);
    throw InputError(file.string() + ": could not copy the map to migrate it (" + msg + ")");
  }
  return mem;
}

void configure(sqlite3* h, const OpenOptions& o) {
  sqlite3_busy_timeout(h, o.busy_timeout_ms);
  exec_on(h, "PRAGMA cache_size = -" + std::to_string(o.cache_mib * 1024), "cache_size");
  if (!o.read_only) {
    exec_on(h, "PRAGMA journal_mode = WAL", "journal_mode");
    // Started over, the WAL file keeps its size unless told: cut it back to what a restart allows.
    exec_on(h, "PRAGMA journal_size_limit = " + std::to_string(kWalRestartBytes), "journal_size_limit");
    exec_on(h, o.synchronous == Synchronous::full ? "PRAGMA synchronous = FULL" : "PRAGMA synchronous = NORMAL",
            "synchronous");
  }
  exec_on(h, "PRAGMA foreign_keys = ON", "foreign_keys");
}

bool looks_like_sqlite(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  char header[16] = {};
  in.read(header, 16);
  return in.gcount() == 0 || std::string(header, 15) == "SQLite format 3";
}

}  // namespace

Database::Database(sqlite3* handle, std::filesystem::path file) : db_(handle), file_(std::move(file)) {}
Database::Database(Database&& o) noexcept
    : db_(std::exchange(o.db_, nullptr)),
      file_(std::move(o.file_)),
      frame_(std::move(o.frame_)),
      stmts_(std::move(o.stmts_)),
      regions_(std::move(o.regions_)),
      checkpointer_(std::move(o.checkpointer_)),
      observations_per_location_(o.observations_per_location_) {}
Database& Database::operator=(Database&& o) noexcept {
  if (this != &o) {
    close();
    db_ = std::exchange(o.db_, nullptr);
    file_ = std::move(o.file_);
    frame_ = std::move(o.frame_);
    stmts_ = std::move(o.stmts_);
    regions_ = std::move(o.regions_);
    checkpointer_ = std::move(o.checkpointer_);
    observations_per_location_ = o.observations_per_location_;
  }
  return *this;
}
Database::~Database() { close(); }

void Database::close() noexcept {
  checkpointer_.reset();
  stmts_.reset();  // statements before the handle
  if (!db_) return;
  // A closed map is one file: out of WAL mode, readers opened later (read-only, as the merge and
  // the exports open it) need no -wal and -shm beside it, and cannot leave them behind. When
  // another connection still has the file open the switch fails, harmlessly: it stays in WAL mode
  // and the last writer to close does it.
  if (sqlite3_db_readonly(db_, "main") == 0)
    sqlite3_exec(db_, "PRAGMA journal_mode = DELETE", nullptr, nullptr, nullptr);
  sqlite3_close(db_);
  db_ = nullptr;
}

Database Database::open(const std::filesystem::path& file, const geo::Geodetic& origin, OpenOptions options) {
  const bool exists = std::filesystem::exists(file);
  // Refuse a foreign file before SQLite touches it (it would not write, but WAL mode would).
  if (exists && !looks_like_sqlite(file)) throw InputError(file.string() + ": not an SQLite database");
  if (!exists) geo::validate_geodetic(origin, file.string() + ": origin");
  auto open_it = [&]() -> Database {
    sqlite3* h = open_handle(file, !exists, options.read_only);
    Database db(h, file);
    // Small pages: a frame touches a dozen scattered pages, and every byte of them goes through the
    // WAL; 1 KiB pages write a quarter of what the 4 KiB default would. Only a new file can choose.
    if (!exists) exec_on(h, "PRAGMA page_size = " + std::to_string(options.page_size_bytes), "page_size");
    const int version = read_user_version(h, file);
    if (version < 0)
      throw InputError(file.string() + ": schema version " + std::to_string(version) + " is not a map's; not opened");
    if (version > kSchemaVersion)
      throw InputError(file.string() + ": schema version " + std::to_string(version) +
                       " is newer than this program's " + std::to_string(kSchemaVersion) + "; not opened");
    if (version == 0 && exists && db.query_int("SELECT count(*) FROM sqlite_master") > 0)
      throw InputError(file.string() + ": an SQLite database, but not a sar map (no user_version)");
    if (version < kSchemaVersion && options.read_only) {
      // An older map read without touching it (a flight of an earlier build analysed after
      // landing): migrated in a private copy in memory, whose errors name the file.
      if (version == 0) throw InputError(file.string() + ": an empty map, and opened read-only");
      db = Database(copy_to_memory(h, file), file);
      h = db.db_;
      try {
        configure(h, options);
        migrate(h, version, kSchemaVersion, nullptr);
      } catch (const std::exception& e) {
        const std::string what = e.what(), unnamed = "map: ";
        throw InputError(file.string() + ": " + (what.rfind(unnamed, 0) == 0 ? what.substr(unnamed.size()) : what));
      }
    } else {
      configure(h, options);
      if (version < kSchemaVersion) migrate(h, version, kSchemaVersion, version == 0 ? &origin : nullptr);
    }
    if (!options.read_only && options.background_checkpoint) {
      exec_on(h, "PRAGMA wal_autocheckpoint = 0", "wal_autocheckpoint");
      db.checkpointer_ = std::make_unique<Checkpointer>(file, options.checkpoint_interval_ms);
    }
    try {
      db.stmts_ = std::make_unique<Statements>(h);
      db.load_origin();
      db.load_regions();
      (void)db.query_int("SELECT COUNT(*) FROM merged_from");  // the table merge reads
    } catch (const RuntimeFault& e) {
      // The schema said it is a map of this version, but its tables are not (a tampered file).
      throw InputError(file.string() + ": its tables are not a map's (" + e.what() + ")");
    }
    const std::string retention = db.query_text("SELECT value FROM map_settings WHERE key = 'observations_per_location'");
    const auto n = geo::parse_decimal(retention);
    if (!n || *n < 1 || *n > 1e6 || *n != std::floor(*n))
      throw InputError(file.string() + ": map_settings observations_per_location '" + retention.substr(0, 20) +
                       "' is not a whole number in [1, 1000000]");
    db.observations_per_location_ = static_cast<int>(*n);
    // Its identity and the maps it holds decide what a merge may count: each must be one.
    const auto uid_rows = db.query_int("SELECT COUNT(*) FROM map_settings WHERE key = 'map_uid'");
    if (uid_rows != 1)
      throw InputError(file.string() + ": map_settings holds " + std::to_string(uid_rows) +
                       " map_uid rows; a map has one identity");
    const std::vector<std::string> holds = db.holds_maps();
    for (std::size_t i = 0; i < holds.size(); ++i)
      if (!is_map_uid(holds[i]))
        throw InputError(file.string() + (i == 0 ? ": map_settings map_uid '" : ": merged_from map_uid '") +
                         holds[i].substr(0, 40) + "' is not a map's identity (32 lower-case hex digits)");
    return db;
  };
  if (!exists) return open_it();
  // Whatever SQLite cannot do with a file it was given is that file's fault: a refusal naming it.
  try {
    return open_it();
  } catch (const RuntimeFault& e) {
    throw InputError(file.string() + ": not a readable map (" + e.what() + ")");
  }
}

Database Database::open_existing(const std::filesystem::path& file, OpenOptions options) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) throw InputError(file.string() + ": no such map file");
  // An empty file is an empty SQLite database to SQLite, which would make it a map at (0, 0, 0).
  if (std::filesystem::file_size(file, ec) == 0) throw InputError(file.string() + ": an empty file, not a map");
  return open(file, {}, options);
}

void Database::create_at_version(const std::filesystem::path& file, const geo::Geodetic& origin, int version) {
  if (std::filesystem::exists(file)) throw InputError(file.string() + ": exists already");
  sqlite3* h = open_handle(file, true, false);
  try {
    configure(h, {});
    migrate(h, 0, version, &origin);
  } catch (...) {
    sqlite3_close(h);
    throw;
  }
  sqlite3_close(h);
}

Database::CacheCounters Database::cache_counters() const {
  CacheCounters c;
  int cur = 0, hi = 0;
  sqlite3_db_status(db_, SQLITE_DBSTATUS_CACHE_HIT, &cur, &hi, 0);
  c.hits = cur;
  sqlite3_db_status(db_, SQLITE_DBSTATUS_CACHE_MISS, &cur, &hi, 0);
  c.misses = cur;
  sqlite3_db_status(db_, SQLITE_DBSTATUS_CACHE_WRITE, &cur, &hi, 0);
  c.writes = cur;
  sqlite3_db_status(db_, SQLITE_DBSTATUS_CACHE_SPILL, &cur, &hi, 0);
  c.spills = cur;
  return c;
}

void Database::verify() const {
  const std::string quick = query_text("PRAGMA quick_check(1)");
  if (quick != "ok")
    throw InputError(file_.string() + ": damaged (SQLite's quick_check: " + quick.substr(0, 120) + ")");
  (void)locations();
}

void Database::checkpoint() {
  // Two checkpoints at once: the second fails at once with SQLITE_BUSY (it does not wait on the
  // other), so the background connection's must not run meanwhile (a flight's last checkpoint
  // failed with "database is locked" in about 2 % of runs).
  std::unique_lock<std::mutex> background_idle;
  if (checkpointer_) background_idle = std::unique_lock(checkpointer_->mutex);
  if (sqlite3_wal_checkpoint_v2(db_, nullptr, SQLITE_CHECKPOINT_TRUNCATE, nullptr, nullptr) != SQLITE_OK)
    sql_fail(db_, "checkpoint");
}

int Database::schema_version() const { return static_cast<int>(query_int("PRAGMA user_version")); }

void Database::exec(const std::string& sql) const { exec_on(db_, sql, sql.substr(0, 40)); }

std::int64_t Database::query_int(const std::string& sql) const {
  Statement s(db_, sql);
  return s.step() && !s.null(0) ? s.i(0) : 0;
}

std::string Database::query_text(const std::string& sql) const {
  Statement s(db_, sql);
  return s.step() ? s.s(0) : "";
}

double Database::body_time_s(const std::vector<std::int64_t>& location_ids) const {
  if (location_ids.empty()) return 0.0;
  std::string ids;
  for (const std::int64_t id : location_ids) ids += (ids.empty() ? "" : ",") + std::to_string(id);
  Statement s(db_, "SELECT COALESCE(SUM(dt_s), 0) FROM frames WHERE id IN (SELECT DISTINCT frame_id FROM observations "
                   "WHERE body = 1 AND location_id IN (" + ids + "))");
  return s.step() ? s.d(0) : 0.0;
}

Database::Classified Database::how_classified(std::int64_t a, std::int64_t b) const {
  Statement shared(
      db_,
      "SELECT EXISTS (SELECT 1 FROM observations x JOIN observations y ON y.frame_id = x.frame_id "
      "WHERE x.location_id = ? AND y.location_id = ? AND x.body = 1 AND y.body = 1)");
  shared.bind(a).bind(b);
  if (shared.step() && shared.i(0) != 0) return Classified::in_one_frame;
  // What a ground station's copy holds too (the classified observations the vehicle kept, and
  // the location's row), so a copy is merged as the vehicle's own map would be.
  struct Record {
    double t_body_s = 0, kept_body_s = 0, first_seen_s = 0, last_seen_s = 0;
    std::optional<double> first_body_s;                            // kept
    bool pruned() const { return t_body_s > kept_body_s + 1e-6; }  // classified frames forgotten
    // Where the forgotten ones lay: before the first kept.
    double pruned_until_s() const { return first_body_s.value_or(last_seen_s); }
  };
  const auto record = [&](std::int64_t id) {
    Statement s(
        db_,
        "SELECT l.t_body_s, l.first_seen_s, l.last_seen_s, (SELECT COALESCE(SUM(dt_s), 0) FROM frames "
        "WHERE id IN (SELECT frame_id FROM observations WHERE location_id = ?1 AND body = 1)), "
        "(SELECT MIN(t_s) FROM observations WHERE location_id = ?1 AND body = 1) FROM locations l "
        "WHERE l.id = ?1");
    s.bind(id);
    Record r;
    if (!s.step()) return r;
    r.t_body_s = s.d(0), r.first_seen_s = s.d(1), r.last_seen_s = s.d(2), r.kept_body_s = s.d(3);
    if (!s.null(4)) r.first_body_s = s.d(4);
    return r;
  };
  const Record ra = record(a), rb = record(b);
  if (!(ra.t_body_s > 0) || !(rb.t_body_s > 0)) return Classified::never_both;
  const auto classified_between = [&](std::int64_t id, double from_s, double to_s) {
    Statement s(
        db_,
        "SELECT EXISTS (SELECT 1 FROM observations WHERE location_id = ? AND body = 1 AND t_s >= ? AND "
        "t_s <= ?)");
    s.bind(id).bind(from_s).bind(to_s);
    return s.step() && s.i(0) != 0;
  };
  // Forgotten classifications may have been the other's frames: when they lay where the other
  // was classified (kept, or forgotten too), nothing tells.
  const auto forgotten_with = [&](const Record& r, const Record& other, std::int64_t other_id) {
    if (!r.pruned()) return false;
    if (classified_between(other_id, r.first_seen_s, r.pruned_until_s())) return true;
    return other.pruned() && other.first_seen_s <= r.pruned_until_s() &&
           r.first_seen_s <= other.pruned_until_s();
  };
  if (forgotten_with(ra, rb, b) || forgotten_with(rb, ra, a)) return Classified::maybe_two;
  // While both were seen, were both classified? Two bodies side by side are, by turns if not in
  // one frame; one body whose position moved takes its classifications to the new place.
  const double from_s = std::max(ra.first_seen_s, rb.first_seen_s),
               to_s = std::min(ra.last_seen_s, rb.last_seen_s);
  if (from_s > to_s) return Classified::on_separate_looks;
  const auto classified_while = [&](const Record& r, std::int64_t id) {
    return classified_between(id, from_s, to_s) ||
           (r.pruned() && r.first_seen_s <= to_s && from_s <= r.pruned_until_s());
  };
  return classified_while(ra, a) && classified_while(rb, b) ? Classified::maybe_two
                                                            : Classified::on_separate_looks;
}

void Database::load_origin() {
  Statement s(db_, "SELECT lat_deg, lon_deg, alt_m FROM map_origin WHERE id = 1");
  if (!s.step()) throw InputError(file_.string() + ": map_origin is empty");
  frame_ = std::make_unique<geo::LocalFrame>(geo::Geodetic{s.d(0), s.d(1), s.d(2)});
}

Database::Transaction::Transaction(Database& db) : db_(&db) { db.exec("BEGIN IMMEDIATE"); }
Database::Transaction::~Transaction() {
  if (!done_) sqlite3_exec(db_->db_, "ROLLBACK", nullptr, nullptr, nullptr);
}
void Database::Transaction::commit() {
  db_->exec("COMMIT");
  done_ = true;
}

// ---------------------------------------------------------------------------------------------
// Excluded regions

namespace {

struct ParsedRegion {
  std::string kind, name, geojson;
  geo::MultiPolygon shape;  // local metres
};

std::vector<ParsedRegion> parse_regions(const std::string& text, const std::string& source,
                                        const geo::LocalFrame& frame) {
  std::vector<ParsedRegion> out;
  const std::vector<geo::PolygonFeature> features = geo::parse_polygon_features(text, source, frame);
  for (std::size_t i = 0; i < features.size(); ++i) {
    if (!geo::is_exclusion(features[i])) continue;  // a plan's survey polygon or inclusion zone
    const auto& props = features[i].properties;
    ParsedRegion r;
    r.kind = props.contains("kind") && props["kind"].is_string() ? props["kind"].get<std::string>() : "custom";
    if (std::find(std::begin(geo::kExcludedKinds), std::end(geo::kExcludedKinds), r.kind) == std::end(geo::kExcludedKinds))
      throw InputError(source + ": feature " + std::to_string(i) + ": properties.kind '" + r.kind +
                       "' is not one of water, building, road, no_fly, custom");
    r.name = props.contains("name") && props["name"].is_string() ? props["name"].get<std::string>() : "";
    r.geojson = features[i].geometry.dump();
    r.shape = features[i].shape;
    out.push_back(std::move(r));
  }
  return out;
}

}  // namespace

Database::RegionImport Database::import_excluded_regions(const std::string& text, const std::string& source) {
  const std::vector<ParsedRegion> regions = parse_regions(text, source, *frame_);  // all checked first
  Transaction tx(*this);
  // The stored regions of the kind and name whose boxes meet this one's (the R*Tree answers).
  Statement stored(db_, "SELECT e.id, e.area_m2 FROM excluded_regions_rtree r JOIN excluded_regions e ON e.id = r.id "
                        "WHERE r.min_north_m <= ?1 AND r.max_north_m >= ?2 AND r.min_east_m <= ?3 AND "
                        "r.max_east_m >= ?4 AND e.kind = ?5 AND e.name = ?6");
  Statement insert(db_, "INSERT INTO excluded_regions (kind, name, geojson, area_m2) VALUES (?, ?, ?, ?)");
  Statement rtree(db_, "INSERT INTO excluded_regions_rtree VALUES (?, ?, ?, ?, ?)");
  RegionImport counts;
  std::map<std::int64_t, const geo::MultiPolygon*> taken;  // this import's, not yet in regions_
  for (const auto& r : regions) {
    double min_n = 1e300, max_n = -1e300, min_e = 1e300, max_e = -1e300;
    for (const auto& polygon : r.shape) {
      const geo::Box box = geo::bounding_box(polygon);  // x = east, y = north
      min_n = std::min(min_n, box.min_corner().y());
      max_n = std::max(max_n, box.max_corner().y());
      min_e = std::min(min_e, box.min_corner().x());
      max_e = std::max(max_e, box.max_corner().x());
    }
    const double area_m2 = geo::area_m2(r.shape);
    // The same kind, name and ground: a region drawn again from another vertex, or the other way
    // round, is the region stored (its area first: a cheap refusal of most others).
    bool known = false;
    stored.reset().bind(max_n).bind(min_n).bind(max_e).bind(min_e).bind(r.kind).bind(r.name);
    while (!known && stored.step()) {
      if (std::abs(stored.d(1) - area_m2) > 1e-9 * std::max(1.0, area_m2)) continue;
      const std::int64_t id = stored.i(0);
      const auto old = regions_.find(id);
      const auto now = taken.find(id);
      const geo::MultiPolygon* shape = old != regions_.end() ? &old->second : now != taken.end() ? now->second : nullptr;
      known = shape && geo::same_ground(*shape, r.shape);
    }
    stored.reset();
    if (known) {
      ++counts.already_stored;
      continue;
    }
    ++counts.imported;
    insert.reset().bind(r.kind).bind(r.name).bind(r.geojson).bind(area_m2).run();
    const std::int64_t id = sqlite3_last_insert_rowid(db_);
    rtree.reset().bind(id).bind(min_n).bind(max_n).bind(min_e).bind(max_e).run();
    taken.emplace(id, &r.shape);
  }
  tx.commit();
  load_regions();
  return counts;
}

Database::RegionImport Database::import_excluded_regions_file(const std::filesystem::path& file) {
  return import_excluded_regions(geo::read_text_file(file), file.string());
}

void Database::load_regions() {
  regions_.clear();
  Statement s(db_, "SELECT id, geojson FROM excluded_regions");
  while (s.step()) {
    auto features = geo::parse_polygon_features(s.s(1), "excluded region " + std::to_string(s.i(0)), *frame_);
    geo::MultiPolygon shape = std::move(features.at(0).shape);
    regions_[s.i(0)] = std::move(shape);
  }
}

bool Database::is_excluded(double north_m, double east_m) const {
  if (regions_.empty()) return false;
  Statement& q = stmts_->regions_near;
  q.reset().bind(north_m).bind(east_m);
  bool inside = false;
  while (q.step())
    if (const auto it = regions_.find(q.i(0)); it != regions_.end() && geo::contains(it->second, north_m, east_m))
      inside = true;
  q.reset();
  return inside;
}

int Database::excluded_region_count() const { return static_cast<int>(regions_.size()); }

std::vector<std::tuple<std::string, std::string, std::string>> Database::excluded_region_rows() const {
  Statement q(db_, "SELECT kind, name, geojson FROM excluded_regions ORDER BY id");
  std::vector<std::tuple<std::string, std::string, std::string>> out;
  while (q.step()) out.emplace_back(q.s(0), q.s(1), q.s(2));
  return out;
}

// ---------------------------------------------------------------------------------------------
// Identity

std::string Database::map_uid() const { return query_text("SELECT value FROM map_settings WHERE key = 'map_uid'"); }

std::vector<std::string> Database::holds_maps() const {
  std::vector<std::string> out{map_uid()};
  Statement q(db_, "SELECT map_uid FROM merged_from ORDER BY map_uid");
  while (q.step()) out.push_back(q.s(0));
  return out;
}

void Database::add_merged_from(const std::string& uid, const std::string& file) {
  Statement s(db_, "INSERT OR IGNORE INTO merged_from (map_uid, file) VALUES (?, ?)");
  s.bind(uid).bind(file).run();
}

// ---------------------------------------------------------------------------------------------
// Flights, frames, locations

std::int64_t Database::add_flight(const std::string& vehicle_id, const std::string& mission, double started_s) {
  Statement s(db_, "INSERT INTO flights (vehicle_id, mission, started_s) VALUES (?, ?, ?)");
  s.bind(vehicle_id).bind(mission).bind(started_s).run();
  return sqlite3_last_insert_rowid(db_);
}

std::int64_t Database::add_frame(std::int64_t flight_id, std::int64_t frame_index, double t_s, double dt_s,
                                 int candidates, int dropped_excluded) {
  stmts_->insert_frame.reset().bind(flight_id).bind(frame_index).bind(t_s).bind(dt_s).bind(candidates).bind(
      dropped_excluded);
  stmts_->insert_frame.run();
  return sqlite3_last_insert_rowid(db_);
}

std::vector<Location> Database::locations_in_box(double min_n, double max_n, double min_e, double max_e) const {
  Statement& q = stmts_->in_box;
  q.reset().bind(max_n).bind(min_n).bind(max_e).bind(min_e);
  std::vector<Location> out;
  while (q.step()) out.push_back(read_location(q));
  q.reset();
  return out;
}

std::optional<Location> Database::nearest_location(double north_m, double east_m, double radius_m) const {
  std::optional<Location> best;
  double best_m = radius_m;
  for (auto& l : locations_in_box(north_m - radius_m, north_m + radius_m, east_m - radius_m, east_m + radius_m)) {
    const double d = std::hypot(l.north_m - north_m, l.east_m - east_m);
    if (d <= best_m) {
      best_m = d;
      best = std::move(l);
    }
  }
  return best;
}

namespace {

// The latest look's columns, in kLocationColumns' order.
Statement& bind_look_columns(Statement& s, const Location& l) {
  return s.bind(l.look_t_frame_s).bind(l.look_t_body_s).bind(l.look_last_s).bind(l.look_confirmed ? 1 : 0);
}

// The location columns in the order both insert_location and update_location list them.
void bind_location_columns(Statement& s, const Location& l, const geo::Geodetic& g) {
  s.bind(l.north_m)
      .bind(l.east_m)
      .bind(g.lat_deg)
      .bind(g.lon_deg)
      .bind(l.n_obs)
      .bind(l.t_frame_s)
      .bind(l.t_body_s)
      .bind(l.first_seen_s)
      .bind(l.last_seen_s)
      .bind(std::string(to_text(l.status)))
      .bind(l.m2_nn)
      .bind(l.m2_ne)
      .bind(l.m2_ee)
      .bind(l.colour_checked ? 1 : 0);
  bind_look_columns(s, l);
}

}  // namespace

namespace {

Location::IndexBox index_box_around(const Location& l) {
  return {l.north_m - Location::kIndexSlack_m, l.north_m + Location::kIndexSlack_m, l.east_m - Location::kIndexSlack_m,
          l.east_m + Location::kIndexSlack_m};
}

}  // namespace

std::int64_t Database::insert_location(Location l) {
  bind_location_columns(stmts_->insert_location.reset(), l, frame_->to_geodetic({l.north_m, l.east_m, 0.0}));
  stmts_->insert_location.run();
  const std::int64_t id = sqlite3_last_insert_rowid(db_);
  const Location::IndexBox b = index_box_around(l);
  stmts_->insert_location_rtree.reset().bind(id).bind(b.min_north_m).bind(b.max_north_m).bind(b.min_east_m).bind(
      b.max_east_m);
  stmts_->insert_location_rtree.run();
  return id;
}

void Database::update_location_times(const Location& l) {
  Statement& s = stmts_->update_location_times.reset();
  s.bind(l.t_frame_s).bind(l.t_body_s).bind(std::string(to_text(l.status)));
  bind_look_columns(s, l).bind(l.id).run();
}

void Database::update_location(const Location& l) {
  bind_location_columns(stmts_->update_location.reset(), l, frame_->to_geodetic({l.north_m, l.east_m, 0.0}));
  stmts_->update_location.bind(l.id).run();
  // The index box is rewritten only when the mean leaves it: most merges move a mean by
  // centimetres, and an R*Tree update (delete, reinsert, maybe a split) is the frame's dearest write.
  if (l.index_box && l.index_box->contains(l.north_m, l.east_m)) return;
  const Location::IndexBox b = index_box_around(l);
  stmts_->update_location_rtree.reset().bind(l.id).bind(b.min_north_m).bind(b.max_north_m).bind(b.min_east_m).bind(
      b.max_east_m);
  stmts_->update_location_rtree.run();
}

void Database::insert_observation(std::int64_t location_id, std::int64_t frame_id, double t_s, double north_m,
                                  double east_m, bool body, int location_n_obs) {
  stmts_->insert_observation.reset().bind(location_id).bind(frame_id).bind(t_s).bind(north_m).bind(east_m).bind(
      body ? 1 : 0);
  stmts_->insert_observation.run();
  // Bounded retention: drop what lies beyond the newest observations_per_location rows, every
  // 32nd observation of a location (a trim per observation would cost each frame a sorted scan).
  if (location_n_obs <= observations_per_location_ || location_n_obs % kTrimEvery != 0) return;
  stmts_->trim_observations.reset().bind(location_id).bind(observations_per_location_);
  stmts_->trim_observations.run();
}

std::vector<BodyObservation> Database::body_observations_after(std::int64_t after_id) const {
  Statement s(db_, "SELECT o.id, o.location_id, o.frame_id, o.t_s, f.dt_s, o.north_m, o.east_m FROM observations o "
                   "JOIN frames f ON f.id = o.frame_id WHERE o.body = 1 AND o.id > ? ORDER BY o.id");
  s.bind(after_id);
  std::vector<BodyObservation> out;
  while (s.step()) out.push_back({s.i(0), s.i(1), s.i(2), s.d(3), s.d(4), s.d(5), s.d(6)});
  return out;
}

std::int64_t Database::first_kept_observation_id(std::int64_t location_id) const {
  Statement s(db_, "SELECT COALESCE(MIN(id), 0) FROM observations WHERE location_id = ?");
  s.bind(location_id);
  return s.step() ? s.i(0) : 0;
}

void Database::store_location_copy(const Location& l) {
  if (l.id <= 0) throw InputError(file_.string() + ": a copied location needs its id (got " + std::to_string(l.id) + ")");
  Statement del(db_, "DELETE FROM locations_rtree WHERE id = ?");
  del.bind(l.id).run();
  Statement s(db_, "INSERT OR REPLACE INTO locations (" + location_columns() + ", id) VALUES (" +
                       location_placeholders() + ", ?)");
  bind_location_columns(s, l, frame_->to_geodetic({l.north_m, l.east_m, 0.0}));
  s.bind(l.id).run();
  const Location::IndexBox b = index_box_around(l);
  stmts_->insert_location_rtree.reset().bind(l.id).bind(b.min_north_m).bind(b.max_north_m).bind(b.min_east_m).bind(
      b.max_east_m);
  stmts_->insert_location_rtree.run();
}

void Database::store_body_observation_copy(const BodyObservation& o) {
  // The frame row carries the time credit body_time_s sums; its flight is the copy's one flight.
  std::int64_t flight = query_int("SELECT COALESCE(MIN(id), 0) FROM flights");
  if (flight == 0) flight = add_flight("copy", "", 0.0);
  Statement f(db_, "INSERT OR IGNORE INTO frames (id, flight_id, frame_index, t_s, dt_s, candidates, dropped_excluded) "
                   "VALUES (?, ?, ?, ?, ?, 0, 0)");
  f.bind(o.frame_id).bind(flight).bind(o.frame_id).bind(o.t_s).bind(o.frame_dt_s).run();
  Statement s(db_, "INSERT OR IGNORE INTO observations (id, location_id, frame_id, t_s, north_m, east_m, body) VALUES "
                   "(?, ?, ?, ?, ?, ?, 1)");
  s.bind(o.id).bind(o.location_id).bind(o.frame_id).bind(o.t_s).bind(o.north_m).bind(o.east_m).run();
}

void Database::forget_observations_before(std::int64_t location_id, std::int64_t first_kept_id) {
  Statement s(db_, "DELETE FROM observations WHERE location_id = ? AND id < ?");
  s.bind(location_id).bind(first_kept_id).run();
}

void Database::store_peer_body(const PeerBody& b) {
  Statement s(db_, "INSERT OR REPLACE INTO peer_bodies (vehicle_id, location_id, north_m, east_m, t_s, p_body) VALUES "
                   "(?, ?, ?, ?, ?, ?)");
  s.bind(b.vehicle_id).bind(b.location_id).bind(b.north_m).bind(b.east_m).bind(b.t_s).bind(b.p_body).run();
}

std::vector<PeerBody> Database::peer_bodies() const {
  Statement s(db_, "SELECT vehicle_id, location_id, north_m, east_m, t_s, p_body FROM peer_bodies ORDER BY vehicle_id, location_id");
  std::vector<PeerBody> out;
  while (s.step()) out.push_back({s.s(0), s.i(1), s.d(2), s.d(3), s.d(4), s.d(5)});
  return out;
}

std::vector<Location> Database::locations(std::optional<LocationStatus> status) const {
  Statement s(db_, "SELECT id, " + location_columns() + " FROM locations" +
                       std::string(status ? " WHERE status = ?" : "") + " ORDER BY id");
  if (status) s.bind(std::string(to_text(*status)));
  std::vector<Location> out;
  while (s.step()) out.push_back(read_location(s));
  return out;
}

std::int64_t Database::count_rows(const std::string& table) const {
  static const std::regex ident("^[a-z_]+$");
  if (!std::regex_match(table, ident)) throw InternalError("count_rows: bad table name");
  return query_int("SELECT count(*) FROM " + table);
}

// ---------------------------------------------------------------------------------------------
// Merge

int merge_maps(const std::vector<std::filesystem::path>& inputs, const std::filesystem::path& output,
               const SaliencyRule& rule) {
  geo::validate_parameters(saliency_rule_parameters(), rule, "saliency");
  if (inputs.empty()) throw InputError("merge: no input maps");
  if (std::filesystem::exists(output)) throw InputError(output.string() + ": exists already; not overwritten");
  // One map twice would count its time twice (T_frame doubled): the same file, or a copy of it.
  std::error_code ec;
  for (std::size_t i = 0; i < inputs.size(); ++i)
    for (std::size_t j = i + 1; j < inputs.size(); ++j)
      if (std::filesystem::equivalent(inputs[i], inputs[j], ec) ||
          (std::filesystem::file_size(inputs[i], ec) == std::filesystem::file_size(inputs[j], ec) &&
           geo::read_text_file(inputs[i]) == geo::read_text_file(inputs[j])))
        throw InputError(inputs[j].string() + ": the same map as " + inputs[i].string() + "; each map is merged once");
  // Written beside the output and renamed when whole: a failed merge leaves nothing behind.
  const std::filesystem::path partial = output.string() + ".partial";
  std::filesystem::remove(partial, ec);
  struct Cleanup {
    std::filesystem::path file;
    bool done = false;
    ~Cleanup() {
      std::error_code e;
      if (!done) std::filesystem::remove(file, e);
    }
  } cleanup{partial};
  std::vector<Database> sources;
  for (const auto& in : inputs) {
    sources.push_back(Database::open_existing(in, {.read_only = true}));
    sources.back().verify();  // a damaged input refused before anything is written
  }
  // One search's maps: another's, on a tangent plane thousands of km away, would merge distorted.
  constexpr double kFarthestOrigin_m = 100'000.0;
  for (std::size_t i = 1; i < sources.size(); ++i) {
    const double apart_m = sources.front().frame().to_ned(sources[i].frame().origin()).head<2>().norm();
    if (!(apart_m <= kFarthestOrigin_m))
      throw InputError(inputs[i].string() + ": its origin lies " + std::to_string(apart_m / 1000.0) + " km from " +
                       inputs.front().string() + "'s; maps of one search are merged (at most " +
                       std::to_string(kFarthestOrigin_m / 1000.0) + " km apart)");
  }
  // A merged map holds its inputs: merged again with one of them (or with another merged map of
  // one of them), that map's time would count twice.
  std::map<std::string, std::size_t> holder;
  for (std::size_t i = 0; i < sources.size(); ++i)
    for (const std::string& uid : sources[i].holds_maps()) {
      const auto [it, fresh] = holder.emplace(uid, i);
      if (!fresh && it->second != i)
        throw InputError(inputs[i].string() + " and " + inputs[it->second].string() + " both hold map " + uid +
                         " (one is merged from the other, or both from it); its time would count twice: merge each "
                         "vehicle's map once");
    }
  std::optional<Database> written(Database::open(partial, sources.front().frame().origin()));
  Database& out = *written;
  // What one map saw of a cluster over one stretch of time. Two locations of the same map that
  // were in view over the same stretch (a body split in two by the online merge as its mean
  // drifted) shared their frames: their times overlap, so the longer one stands for both. Maps
  // of different vehicles, or separate stretches, add up.
  struct Stretch {
    std::size_t source;
    double first_s, last_s, t_frame_s, t_body_s;
    std::vector<std::int64_t> ids;  // the source's locations in it
    std::vector<Eigen::Vector2d> at;  // theirs (north, east), in the merged map's frame
    bool look_confirmed;            // one of the map's own looks in it passed the rule alone
  };
  struct Source {
    Location l;
    std::size_t index;
  };
  std::vector<Source> all;
  for (std::size_t i = 0; i < sources.size(); ++i)
    for (Location l : sources[i].locations()) {
      // Into the merged map's frame.
      const Eigen::Vector3d ned = out.frame().to_ned(sources[i].frame().to_geodetic({l.north_m, l.east_m, 0.0}));
      l.north_m = ned.x();
      l.east_m = ned.y();
      all.push_back({l, i});
    }
  // Best-observed first, so clusters grow around the strongest evidence.
  std::stable_sort(all.begin(), all.end(), [](const Source& a, const Source& b) { return a.l.n_obs > b.l.n_obs; });
  // Each cluster; its parts with body time; and of those, the ones whose own verdict is not
  // rejected (a stray classification on warm ground beside a body is not where the body is).
  std::vector<Location> merged, classified, trusted;
  const auto where_classified = [&](std::size_t k) -> const Location& {
    return trusted[k].n_obs > 0 ? trusted[k] : classified[k].n_obs > 0 ? classified[k] : merged[k];
  };
  std::vector<std::vector<Stretch>> stretches;
  // Pooled mean and scatter of two groups of observations (Chan et al.); into an empty one, a copy.
  const auto pool = [](Location& m, const Location& l) {
    const double na = m.n_obs, nb = l.n_obs, n = na + nb;
    if (nb <= 0) return;
    const double dn = l.north_m - m.north_m, de = l.east_m - m.east_m;
    m.m2_nn += l.m2_nn + dn * dn * na * nb / n;
    m.m2_ee += l.m2_ee + de * de * na * nb / n;
    m.m2_ne += l.m2_ne + dn * de * na * nb / n;
    m.north_m += dn * nb / n;
    m.east_m += de * nb / n;
    m.n_obs = static_cast<int>(n);
  };
  for (const Source& entry : all) {
    const Location& l = entry.l;
    const std::size_t source = entry.index;  // named, not bound: lambdas below capture them
    // A location counts every frame that sees its position, also after its last observation: it
    // was in view from its first observation for at least t_frame_s. (An approximation: t_frame_s
    // gathered on a later pass lengthens it too; the map keeps no time of last view.)
    const double in_view_until_s = std::max(l.last_seen_s, l.first_seen_s + l.t_frame_s);
    // Seen by this map over the same stretch of time as a body's stretch s.
    const auto together = [&](const Stretch& s) {
      return s.source == source && s.first_s <= in_view_until_s && l.first_seen_s <= s.last_s;
    };
    // Locations of this map seen over the same stretch as l are other bodies, unless one of them
    // was classified on looks of its own and none was classified with l (in one frame, or by
    // turns while both were seen): that body again, its position moved between passes (the error
    // of the relief or of the GPS changing with the view). Parts within merge_radius_m of l are
    // l's own place, and a part never classified says nothing either way.
    const auto apart = [&](const std::vector<Stretch>& cluster) {
      bool same_body = false, seen_with = false;
      for (const Stretch& s : cluster) {
        if (!together(s)) continue;
        for (std::size_t k = 0; k < s.ids.size(); ++k) {
          if ((s.at[k] - Eigen::Vector2d(l.north_m, l.east_m)).norm() <= rule.merge_radius_m) continue;
          seen_with = true;
          switch (sources[source].how_classified(s.ids[k], l.id)) {
            case Database::Classified::in_one_frame:
            case Database::Classified::maybe_two:
              return true;
            case Database::Classified::on_separate_looks:
              same_body = true;
              break;
            case Database::Classified::never_both:
              break;
          }
        }
      }
      return seen_with && !same_body;
    };
    // The nearest body within reach: merge_radius_m, or revisit_merge_radius_m for a body that
    // is not apart from l (two locations seen at once that far apart are two bodies, unless
    // their classifications say one moved; seen at different times, by another vehicle or on
    // another pass, one body).
    // Beyond merge_radius_m a look with a verdict joins a body of the same verdict before a nearer
    // one of the other: a body another vehicle confirmed 4 m off is that vehicle's confirmed body,
    // not the warm ground it rejected 3.7 m off. A look too short for a verdict joins the nearest.
    const Stretch mine{
        source,
        l.first_seen_s,
        in_view_until_s,
        l.t_frame_s,
        l.t_body_s,
        {l.id},
        {Eigen::Vector2d(l.north_m, l.east_m)},
        l.look_confirmed || rule.status(l.look_t_frame_s, l.look_t_body_s) == LocationStatus::confirmed};
    // A stretch's verdict when it has one: confirmed, or rejected after the whole observation time
    // (a candidate, seen too briefly, says nothing either way).
    const auto verdict = [&](const Stretch& s) {
      if (s.look_confirmed) return LocationStatus::confirmed;
      return rule.status(s.t_frame_s, s.t_body_s);
    };
    const auto cluster_verdict = [&](const std::vector<Stretch>& cluster) {
      LocationStatus v = LocationStatus::candidate;
      for (const Stretch& s : cluster) {
        const LocationStatus sv = verdict(s);
        if (sv == LocationStatus::confirmed) return sv;
        if (sv == LocationStatus::rejected) v = sv;
      }
      return v;
    };
    const LocationStatus my_verdict = verdict(mine);
    std::size_t into = merged.size();
    std::pair<int, double> best{3, std::numeric_limits<double>::infinity()};  // (rank, distance)
    const double reach_m = std::max(rule.merge_radius_m, rule.revisit_merge_radius_m);
    for (std::size_t k = 0; k < merged.size(); ++k) {
      const Location& centre = where_classified(k);
      const double d = std::hypot(centre.north_m - l.north_m, centre.east_m - l.east_m);
      if (d > reach_m) continue;
      int rank = 0;
      if (d > rule.merge_radius_m) {
        if (apart(stretches[k])) continue;
        const LocationStatus theirs = cluster_verdict(stretches[k]);
        const bool disagree = my_verdict != LocationStatus::candidate &&
                              theirs != LocationStatus::candidate && my_verdict != theirs;
        rank = disagree ? 2 : 1;
      }
      if (std::make_pair(rank, d) < best) best = {rank, d}, into = k;
    }
    // Where a body is, is where it was classified: the parts with body time, pooled apart. A part
    // never classified (warm ground beside the body, or a look at it that never confirmed) joins
    // the body's times but not its position (the paper world's seed 7: uav1's warm ground 4.6 m
    // from the body uav2 confirmed dragged it from 4.5 to 6.1 m off).
    const bool fresh = into == merged.size();
    if (fresh) {
      merged.push_back(l);
      stretches.push_back({mine});
      classified.push_back({});
      trusted.push_back({});
      into = merged.size() - 1;
    } else {
      pool(merged[into], l);
    }
    if (l.t_body_s > 0) pool(classified[into], l);
    if (l.t_body_s > 0 && rule.status(l) != LocationStatus::rejected) pool(trusted[into], l);
    if (fresh) continue;
    Location& m = merged[into];
    m.first_seen_s = std::min(m.first_seen_s, l.first_seen_s);
    m.last_seen_s = std::max(m.last_seen_s, l.last_seen_s);
    m.colour_checked = m.colour_checked || l.colour_checked;
    auto same = std::find_if(stretches[into].begin(), stretches[into].end(), together);
    if (same == stretches[into].end()) {
      stretches[into].push_back(mine);
    } else {
      // The parts were in view in the same frames, and may both have been classified in one frame
      // (the map credits each location once per frame): the larger of each stands for the look,
      // until the frames below say how much of their body time they shared.
      same->first_s = std::min(same->first_s, mine.first_s);
      same->last_s = std::max(same->last_s, mine.last_s);
      same->t_frame_s = std::max(same->t_frame_s, mine.t_frame_s);
      same->t_body_s = std::max(same->t_body_s, mine.t_body_s);
      same->ids.push_back(l.id);
      same->at.push_back({l.north_m, l.east_m});
      same->look_confirmed = same->look_confirmed || mine.look_confirmed;
    }
  }
  // A look of several parts: its body time is that of the frames any part was classified in, each
  // once (a body the online map split in two is classified in one half's frames or the other's).
  for (std::size_t k = 0; k < merged.size(); ++k) {
    Location& m = merged[k];
    m.t_frame_s = m.t_body_s = 0.0;
    m.look_t_frame_s = m.look_t_body_s = m.look_last_s = 0.0;
    m.look_confirmed = false;
    for (Stretch& s : stretches[k]) {
      if (s.ids.size() > 1)
        s.t_body_s = std::min(s.t_frame_s, std::max(s.t_body_s, sources[s.source].body_time_s(s.ids)));
      m.t_frame_s += s.t_frame_s, m.t_body_s += s.t_body_s;
      // A stretch that passes alone is a look that did: kept, so that merging the merged map
      // again says the same.
      m.look_confirmed = m.look_confirmed || s.look_confirmed ||
                         rule.status(s.t_frame_s, s.t_body_s) == LocationStatus::confirmed;
    }
  }
  Database::Transaction tx(out);
  for (std::size_t k = 0; k < merged.size(); ++k) {
    // A body that one look confirmed on its own stays confirmed: another pass that saw it at the
    // edge of the frame, blurred or from afar adds frames in view but no evidence against it (the
    // classifier almost never fires on ground), and the vehicle has already announced it.
    Location& m = merged[k];
    const Location& c = where_classified(k);
    if (c.n_obs < m.n_obs) {
      // Where it was classified; the ellipse the scatter of those parts (rescaled to the count of
      // every observation, which the location keeps), or of all when they are one observation.
      m.north_m = c.north_m, m.east_m = c.east_m;
      if (c.n_obs > 1) {
        const double scale = (m.n_obs - 1.0) / (c.n_obs - 1.0);
        m.m2_nn = c.m2_nn * scale, m.m2_ee = c.m2_ee * scale, m.m2_ne = c.m2_ne * scale;
      }
    }
    m.status = rule.status(m);
    for (const Stretch& s : stretches[k])
      if (rule.status(s.t_frame_s, s.t_body_s) == LocationStatus::confirmed) m.status = LocationStatus::confirmed;
    out.insert_location(m);
  }
  for (std::size_t i = 0; i < sources.size(); ++i)
    for (const std::string& uid : sources[i].holds_maps()) out.add_merged_from(uid, inputs[i].string());
  tx.commit();
  // The excluded regions of every input with their kinds and names, once each (the import stores
  // a region once).
  nlohmann::json fc = {{"type", "FeatureCollection"}, {"features", nlohmann::json::array()}};
  for (const auto& src : sources)
    for (const auto& [kind, name, geojson] : src.excluded_region_rows()) {
      nlohmann::json geometry = nlohmann::json::parse(geojson, nullptr, false);
      if (geometry.is_discarded()) throw InputError(src.file().string() + ": an excluded region's geojson is not JSON");
      fc["features"].push_back({{"type", "Feature"},
                                {"properties", {{"kind", kind}, {"name", name}}},
                                {"geometry", std::move(geometry)}});
    }
  if (!fc["features"].empty()) out.import_excluded_regions(fc.dump(), "merged regions");
  written.reset();  // closed (single file) before it takes the output's name
  std::filesystem::rename(partial, output);
  cleanup.done = true;
  return static_cast<int>(merged.size());
}

}  // namespace sar::db
