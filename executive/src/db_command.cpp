// `sar db export | merge | import-regions`: the onboard map as files the operators' tools read.
#include <sar/db/database.hpp>
#include <sar/db/export.hpp>
#include <sar/executive/commands.hpp>
#include <sar/geo/error.hpp>
#include <sar/geo/numbers.hpp>

#include <chrono>
#include <fstream>
#include <iostream>
#include <memory>
#include <string_view>

namespace sar::executive {
namespace {

struct ExportOptions {
  std::string db, geojson, kml, csv, gpx, cot;
  bool all = false;
};

int run_export(const ExportOptions& o) {
  if (o.geojson.empty() && o.kml.empty() && o.csv.empty() && o.gpx.empty() && o.cot.empty())
    throw InputError("sar db export: give at least one of --geojson, --kml, --csv, --gpx, --cot");
  // Never write over the map being read (nor one output over another).
  std::error_code ec;
  const std::vector<std::pair<const char*, std::string>> outputs = {
      {"--geojson", o.geojson}, {"--kml", o.kml}, {"--csv", o.csv}, {"--gpx", o.gpx}, {"--cot", o.cot}};
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    const auto& [flag, file] = outputs[i];
    if (file.empty()) continue;
    if (std::filesystem::exists(file, ec) && std::filesystem::equivalent(file, o.db, ec))
      throw InputError(std::string(flag) + " " + file + ": that is the map being exported; not overwritten");
    // Nor another map (a vehicle's, a mission's): an export never stands in for a database.
    if (std::ifstream in;
        std::filesystem::is_regular_file(file, ec) && (in.open(file, std::ios::binary), in)) {
      char head[16] = {};
      in.read(head, sizeof head);
      if (in.gcount() == sizeof head &&
          std::string_view(head, sizeof head) == std::string_view("SQLite format 3\0", 16))
        throw InputError(std::string(flag) + " " + file + ": an SQLite database (a map?); not overwritten");
    }
    for (std::size_t j = i + 1; j < outputs.size(); ++j)
      if (!outputs[j].second.empty() && (std::filesystem::weakly_canonical(outputs[j].second, ec) ==
                                             std::filesystem::weakly_canonical(file, ec) ||
                                         std::filesystem::equivalent(outputs[j].second, file, ec)))
        throw InputError(std::string(outputs[j].first) + " " + file + ": already the file of " + flag);
  }
  const db::Database map = db::Database::open_existing(o.db, {.read_only = true});
  map.verify();  // a damaged map says so rather than giving the ground team what it still reads
  const auto locations = o.all ? map.locations() : map.locations(db::LocationStatus::confirmed);
  if (!o.geojson.empty()) db::write_text(o.geojson, db::to_geojson(locations, map.frame()));
  if (!o.kml.empty()) db::write_text(o.kml, db::to_kml(locations, map.frame()));
  if (!o.csv.empty()) db::write_text(o.csv, db::to_csv(locations));
  if (!o.gpx.empty()) db::write_text(o.gpx, db::to_gpx(locations, {}));
  if (!o.cot.empty()) {  // one event after another, as a TAK stream carries them; dated now
    const double now_s = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
    // Every mission's map is merged.sqlite: its uid (drawn when it was made) keeps two missions'
    // bodies apart in TAK, and the same map exported again moves its markers rather than adding.
    const std::string prefix =
        "sar-" + std::filesystem::path(o.db).stem().string() + "-" + map.map_uid().substr(0, 8);
    std::string events;
    for (const auto& l : locations) events += db::to_cot(l, prefix + "-body-" + std::to_string(l.id), now_s);
    db::write_text(o.cot, events);
  }
  std::cout << locations.size() << (o.all ? " locations" : " confirmed bodies") << " exported from " << o.db << "\n";
  return 0;
}

struct MergeOptions {
  std::vector<std::string> inputs;
  std::string out;
  db::SaliencyRule rule;
};

int run_merge(const MergeOptions& o) {
  std::vector<std::filesystem::path> in(o.inputs.begin(), o.inputs.end());
  const int n = db::merge_maps(in, o.out, o.rule);
  std::cout << n << " locations in " << o.out << "\n";
  return 0;
}

struct ImportOptions {
  std::string db, geojson;
  std::vector<double> origin;
};

int run_import(const ImportOptions& o) {
  geo::Geodetic origin;
  // An empty file (touched, or left by a tool) is no map yet: it needs an origin like an absent one.
  std::error_code size_error;
  const bool was_empty = std::filesystem::is_regular_file(o.db) && std::filesystem::file_size(o.db, size_error) == 0;
  const bool created = !std::filesystem::exists(o.db) || was_empty;
  if (created) {
    if (o.origin.size() != 3)
      throw InputError("--origin LAT,LON,ALT (three numbers) is needed to create " + o.db +
                       (o.origin.empty() ? std::string() : ", got " + std::to_string(o.origin.size())));
    origin = {o.origin[0], o.origin[1], o.origin[2]};
  }
  if (!created && !o.origin.empty() && o.origin.size() != 3)
    throw InputError("--origin: LAT,LON,ALT (three numbers), got " + std::to_string(o.origin.size()));
  db::Database::RegionImport n;
  try {
    db::Database map = db::Database::open(o.db, origin);
    // An existing map keeps its frame: an --origin that is not that frame's would place the
    // regions where the operator did not mean, so it must agree or be left out.
    if (!created && !o.origin.empty()) {
      const geo::Geodetic given{o.origin[0], o.origin[1], o.origin[2]};
      geo::validate_geodetic(given, "--origin");
      const double off_m = map.frame().to_ned(given).norm();
      if (off_m > 0.01)
        throw InputError("--origin: " + o.db + " exists with its own origin, " + geo::format_number(off_m) +
                         " m from the one given; leave --origin out to import into its frame");
    }
    n = map.import_excluded_regions_file(o.geojson);
  } catch (...) {
    // A map this command made and could not fill is removed, so the retry is not refused.
    std::error_code ec;
    if (created)
      for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(o.db + suffix, ec);
    if (was_empty) std::ofstream(o.db, std::ios::trunc);  // as it was
    throw;
  }
  std::cout << n.imported << " excluded regions imported into " << o.db;
  if (n.already_stored) std::cout << " (" << n.already_stored << " already held, or given twice)";
  std::cout << "\n";
  return 0;
}

}  // namespace

void add_db_commands(CLI::App& app, Action& action) {
  CLI::App* dbc = app.add_subcommand("db", "The onboard geographic database");
  dbc->require_subcommand(1);

  auto e = std::make_shared<ExportOptions>();
  CLI::App* ex = dbc->add_subcommand("export", "Confirmed bodies (or every location) as GeoJSON, KML, CSV, GPX or Cursor on Target");
  ex->add_option("DB", e->db, "map file")->required();
  ex->add_option("--geojson", e->geojson, "GeoJSON output");
  ex->add_option("--kml", e->kml, "KML output");
  ex->add_option("--csv", e->csv, "CSV output");
  ex->add_option("--gpx", e->gpx, "GPX output (waypoints for a handheld GPS)");
  ex->add_option("--cot", e->cot, "Cursor on Target events (TAK), one after another");
  ex->add_flag("--all", e->all, "every location, not only confirmed bodies");
  ex->callback([&action, e] { action = [e] { return run_export(*e); }; });

  auto m = std::make_shared<MergeOptions>();
  CLI::App* mg = dbc->add_subcommand("merge", "Merge several vehicles' maps into one");
  mg->add_option("--out", m->out, "merged map (must not exist)")->required();
  mg->add_option("MAPS", m->inputs, "the vehicles' map files")->required();
  const auto& rule = db::saliency_rule_parameters();
  add_parameter_option(mg, rule, "merge_radius_m", "--radius", m->rule);
  add_parameter_option(mg, rule, "min_observation_s", "--min-observation-s", m->rule);
  CLI::Option* threshold = add_parameter_option(mg, rule, "p_body_threshold", "--p-body-threshold", m->rule);
  // The looks a vehicle confirmed (and announced) were judged on board; this judges the rest.
  threshold->description(
      threshold->get_description() +
      "; applied to each merged location's times: a look the onboard map confirmed alone stays confirmed");
  add_parameter_option(mg, rule, "revisit_merge_radius_m", "--revisit-radius", m->rule);
  mg->callback([&action, m] { action = [m] { return run_merge(*m); }; });

  auto i = std::make_shared<ImportOptions>();
  CLI::App* im = dbc->add_subcommand("import-regions", "Import excluded regions from GeoJSON, KML or a .plan's exclusion geofence (all or nothing)");
  im->add_option("DB", i->db, "map file (created when absent)")->required();
  im->add_option("FILE", i->geojson, "polygons with a kind: GeoJSON, KML or a .plan (docs/operator-files.md)")->required();
  im->add_option("--origin", i->origin, "LAT,LON,ALT of a new map's local frame (an existing map's must agree)")->delimiter(',');
  im->callback([&action, i] { action = [i] { return run_import(*i); }; });
}

}  // namespace sar::executive
