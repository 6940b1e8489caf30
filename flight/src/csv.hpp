// CSV as the flight files use it (RFC 4180: comma-separated, a header line, quotes where a field
// holds a comma or a quote), and the state columns shared by frames.csv and telemetry files.
#pragma once

#include <sar/flight/flight.hpp>

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace sar::flight::csv {

/// A CSV file: its header's column positions and its rows (line numbers kept for messages).
struct Table {
  std::string file;
  std::map<std::string, std::size_t> columns;
  struct Row {
    int line = 0;
    std::vector<std::string> cells;
  };
  std::vector<Row> rows;
  [[nodiscard]] bool has(const std::string& column) const { return columns.count(column) > 0; }
};

/// Reads a file; sar::InputError names the file and line of a malformed one (unterminated quote,
/// a repeated column, a row with another number of cells than the header) or one that holds
/// more than `max_rows` rows.
[[nodiscard]] Table read(const std::filesystem::path& file, std::size_t max_rows = 10'000'000);

/// One field for writing: quoted when it must be.
[[nodiscard]] std::string field(const std::string& text);

/// The state of one row (position, attitude, pointing), or the reason it cannot be one: the file,
/// the line and the column ("frames.csv line 12, column yaw_deg: 'abc' is not a number").
struct State {
  double t_s = 0;
  geo::Geodetic position;  ///< altitude in the file's datum
  geo::Attitude vehicle;
  geo::PtuAngles ptu;
  geo::GimbalAttitude gimbal;
};
[[nodiscard]] std::optional<State> parse_state(const Table& table, const Table::Row& row, Pointing pointing,
                                               std::string& problem);

/// Checks that the header holds the columns a state needs for `pointing` and no unknown ones
/// (`extra` names the other columns this kind of file has). sar::InputError names the column.
void check_columns(const Table& table, Pointing pointing, const std::vector<std::string>& extra);

/// Which pointing a header gives: gimbal columns -> gimbal_world, pan/tilt -> ptu.
[[nodiscard]] Pointing pointing_of(const Table& table);

}  // namespace sar::flight::csv
