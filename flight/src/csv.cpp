// CSV reading and the state columns of frames.csv and telemetry files.
#include "csv.hpp"

#include <sar/geo/error.hpp>
#include <sar/geo/numbers.hpp>

#include <cctype>
#include <cmath>
#include <fstream>
#include <set>

namespace sar::flight::csv {
namespace {

// A flight clock may be Unix seconds (1.7e9 now; 1e10 is the year 2286): doubles keep 2 us there.
constexpr double kMaxClock_s = 1e10;

// Splits one record; `more` is set when a quoted field runs past the end of the line.
std::vector<std::string> split(const std::string& line, bool& open_quote) {
  std::vector<std::string> cells(1);
  open_quote = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (open_quote) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        cells.back() += '"';
        ++i;
      } else if (c == '"') {
        open_quote = false;
      } else {
        cells.back() += c;
      }
    } else if (c == '"' && cells.back().empty()) {
      open_quote = true;
    } else if (c == ',') {
      cells.emplace_back();
    } else {
      cells.back() += c;
    }
  }
  return cells;
}

struct Column {
  const char* name;
  double lo, hi;
};

}  // namespace

Table read(const std::filesystem::path& file, std::size_t max_rows) {
  Table t;
  t.file = file.string();
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(file.string() + ": cannot read");
  std::string line;
  int number = 0;
  bool header = true;
  while (std::getline(in, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find('\0') != std::string::npos) throw InputError(file.string() + " line " + std::to_string(number) + ": binary data");
    if (header && line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);  // a UTF-8 byte order mark
    if (line.empty()) continue;
    bool open = false;
    std::vector<std::string> cells = split(line, open);
    if (open) throw InputError(file.string() + " line " + std::to_string(number) + ": a quote is not closed");
    if (header && !cells.empty() && geo::parse_decimal(cells.front()))
      throw InputError(file.string() + " line " + std::to_string(number) +
                       ": the first line holds numbers; it must name the columns (t_s, lat_deg, ...)");
    if (header) {
      for (std::size_t i = 0; i < cells.size(); ++i) {
        if (cells[i].empty()) throw InputError(file.string() + " line 1: column " + std::to_string(i + 1) + " has no name");
        if (!t.columns.emplace(cells[i], i).second)
          throw InputError(file.string() + " line 1: column " + cells[i] + " appears twice");
      }
      header = false;
      continue;
    }
    if (cells.size() != t.columns.size())
      throw InputError(file.string() + " line " + std::to_string(number) + ": " + std::to_string(cells.size()) +
                       " cells, the header has " + std::to_string(t.columns.size()));
    if (t.rows.size() >= max_rows)
      throw InputError(file.string() + ": more than " + std::to_string(max_rows) + " rows");
    t.rows.push_back({number, std::move(cells)});
  }
  if (header) throw InputError(file.string() + ": empty (no header line)");
  return t;
}

std::string field(const std::string& text) {
  if (text.find_first_of(",\"\r\n") == std::string::npos) return text;
  std::string q = "\"";
  for (const char c : text) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

Pointing pointing_of(const Table& t) {
  return t.has("gimbal_pitch_deg") || t.has("gimbal_yaw_deg") || t.has("gimbal_roll_deg") ? Pointing::gimbal_world
                                                                                          : Pointing::ptu;
}

void check_columns(const Table& t, Pointing pointing, const std::vector<std::string>& extra) {
  std::set<std::string> known = {"t_s", "lat_deg", "lon_deg", "alt_m", "roll_deg", "pitch_deg", "yaw_deg"};
  const std::vector<std::string> pointing_columns =
      pointing == Pointing::ptu ? std::vector<std::string>{"pan_deg", "tilt_deg"}
                                : std::vector<std::string>{"gimbal_roll_deg", "gimbal_pitch_deg", "gimbal_yaw_deg"};
  std::vector<std::string> required = {"t_s", "lat_deg", "lon_deg", "alt_m"};
  if (pointing == Pointing::ptu) required.insert(required.end(), {"roll_deg", "pitch_deg", "yaw_deg"});
  for (const auto& c : pointing_columns) {
    known.insert(c);
    required.push_back(c);
  }
  known.insert(extra.begin(), extra.end());
  for (const auto& c : required)
    if (!t.has(c))
      throw InputError(t.file + " line 1: column " + c + " is missing (pointing " + to_string(pointing) + ")");
  for (const auto& [c, _] : t.columns)
    if (!known.count(c)) throw InputError(t.file + " line 1: column " + c + " is not one this file may have");
}

std::optional<State> parse_state(const Table& t, const Table::Row& row, Pointing pointing, std::string& problem) {
  const std::string where = std::filesystem::path(t.file).filename().string() + " line " + std::to_string(row.line);
  // The first bad cell read is the one named (the position's columns read on after one fails).
  const auto fail = [&](const std::string& what) {
    if (problem.empty()) problem = what;
  };
  auto value = [&](const Column& c, std::optional<double> fallback = std::nullopt) -> std::optional<double> {
    const auto it = t.columns.find(c.name);
    if (it == t.columns.end()) return fallback;
    const std::string& cell = row.cells[it->second];
    if (cell.empty()) {
      if (fallback) return fallback;
      fail("bad value: " + where + ", column " + c.name + ": empty");
      return std::nullopt;
    }
    const std::optional<double> v = geo::parse_decimal(cell);
    if (!v) {
      const bool padded = std::isspace(static_cast<unsigned char>(cell.front())) ||
                          std::isspace(static_cast<unsigned char>(cell.back()));
      fail("bad value: " + where + ", column " + c.name + ": '" + cell.substr(0, 40) + "' is not a number" +
           (padded ? " (a blank around it: the separator is a comma alone)" : ""));
      return std::nullopt;
    }
    if (!std::isfinite(*v)) {
      fail("bad value: " + where + ", column " + c.name + ": not finite");
      return std::nullopt;
    }
    if (*v < c.lo || *v > c.hi) {
      // The cell as written: six digits of 1000000028.3 would read as the bound, inside the range.
      fail("bad value: " + where + ", column " + c.name + ": " + cell.substr(0, 40) + " is outside [" +
           geo::format_number(c.lo) + ", " + geo::format_number(c.hi) + "]");
      return std::nullopt;
    }
    return v;
  };
  State s;
  const auto t_s = value({"t_s", -kMaxClock_s, kMaxClock_s});
  const auto lat = value({"lat_deg", -90, 90});
  const auto lon = value({"lon_deg", -180, 180});
  const auto alt = value({"alt_m", -1000, 20000});
  if (!t_s || !lat || !lon || !alt) return std::nullopt;
  // A gimbal in the world frame needs the airframe's attitude only for lever arms: 0 when absent.
  const std::optional<double> level = pointing == Pointing::gimbal_world ? std::optional<double>(0.0) : std::nullopt;
  const auto roll = value({"roll_deg", -360, 360}, level);
  const auto pitch = value({"pitch_deg", -90, 90}, level);
  const auto yaw = value({"yaw_deg", -360, 360}, level);
  if (!roll || !pitch || !yaw) return std::nullopt;
  s.t_s = *t_s;
  s.position = {*lat, *lon, *alt};
  s.vehicle = {geo::deg_to_rad(*roll), geo::deg_to_rad(*pitch), geo::deg_to_rad(*yaw)};
  if (pointing == Pointing::ptu) {
    const auto pan = value({"pan_deg", -360, 360});
    const auto tilt = value({"tilt_deg", -360, 360});
    if (!pan || !tilt) return std::nullopt;
    s.ptu = {geo::deg_to_rad(*pan), geo::deg_to_rad(*tilt)};
  } else {
    const auto gr = value({"gimbal_roll_deg", -360, 360});
    const auto gp = value({"gimbal_pitch_deg", -90, 90});
    const auto gy = value({"gimbal_yaw_deg", -360, 360});
    if (!gr || !gp || !gy) return std::nullopt;
    s.gimbal = {geo::deg_to_rad(*gr), geo::deg_to_rad(*gp), geo::deg_to_rad(*gy)};
  }
  return s;
}

}  // namespace sar::flight::csv
