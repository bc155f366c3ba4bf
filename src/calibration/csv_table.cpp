#include "autopilot/calibration/csv_table.hpp"

#include <charconv>
#include <cmath>
#include <string>
#include <string_view>
#include <vector>

namespace autopilot::calibration {
namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> Split(std::string_view line) {
  std::vector<std::string_view> out;
  size_t start = 0;
  while (true) {
    const size_t comma = line.find(',', start);
    out.push_back(Trim(line.substr(
        start, comma == std::string_view::npos ? std::string_view::npos : comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return out;
}

bool ParseNumber(std::string_view s, double* v) {
  if (s.empty()) return false;
  if (s.front() == '+') s.remove_prefix(1);
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), *v);
  return ec == std::errc() && ptr == s.data() + s.size() && std::isfinite(*v);
}

}  // namespace

core::StatusOr<int> CsvTable::Column(const std::string& name) const {
  for (size_t i = 0; i < columns.size(); ++i) {
    if (columns[i] == name) return static_cast<int>(i);
  }
  std::string known;
  for (const auto& c : columns) known += (known.empty() ? "" : ", ") + c;
  return core::NotFoundError("no column '" + name + "' (columns: " + known + ")");
}

core::StatusOr<CsvTable> ParseCsv(std::string_view text) {
  CsvTable table;
  size_t width = 0;
  bool first = true;
  size_t pos = 0;
  while (pos < text.size()) {
    size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view line = Trim(text.substr(pos, end - pos));
    pos = end + 1;
    if (line.empty() || line.front() == '#') continue;
    const auto fields = Split(line);
    std::vector<double> row;
    bool ok = true;
    for (const auto& f : fields) {
      double v = 0.0;
      if (!ParseNumber(f, &v)) {
        ok = false;
        break;
      }
      row.push_back(v);
    }
    if (first) {
      first = false;
      if (!ok) {
        for (const auto& f : fields) table.columns.emplace_back(f);
        continue;
      }
    }
    // The first data line sets the width (some loggers' headers name fewer columns).
    if (width == 0 && ok) width = row.size();
    if (!ok || row.size() != width) {
      ++table.skipped_lines;
      continue;
    }
    table.rows.push_back(std::move(row));
  }
  if (table.rows.empty()) {
    return core::InvalidArgumentError("no numeric data line (" +
                                      std::to_string(table.skipped_lines) + " malformed)");
  }
  return table;
}

}  // namespace autopilot::calibration
