#pragma once
// A numeric CSV table parsed from text, for the calibration tools' logged captures (IMU,
// magnetometer, steering manoeuvres). Header lines (any non-numeric first line) are kept as
// column names; data lines that do not parse or have the wrong number of fields are counted and
// skipped, never fatal.
// Thread-safety: a value type; Parse is a pure function.

#include <string>
#include <string_view>
#include <vector>

#include "autopilot/core/status.hpp"

namespace autopilot::calibration {

struct CsvTable {
  std::vector<std::string> columns;       // from the header, trimmed; empty without one
  std::vector<std::vector<double>> rows;  // every row has as many fields as the first data row
  int skipped_lines = 0;                  // malformed data lines

  // Index of the column called `name`; an error lists the columns.
  core::StatusOr<int> Column(const std::string& name) const;
};

// Fails only when no data line parses.
core::StatusOr<CsvTable> ParseCsv(std::string_view text);

}  // namespace autopilot::calibration
