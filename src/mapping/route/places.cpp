// Place index: labelled objects, their delivery anchors, folded-name lookup and suggestions.

#include "autopilot/mapping/places.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <unordered_map>

namespace autopilot::mapping {
namespace {

constexpr const char* kLabelKeys[] = {
    "amenity", "shop",       "building", "leisure", "tourism",          "office",
    "craft",   "healthcare", "entrance", "highway", "public_transport", "railway",
    "landuse", "natural",    "barrier",  "place"};
constexpr const char* kPlaceKeys[] = {"name",   "ref",      "building",  "amenity",
                                      "shop",   "entrance", "tourism",   "leisure",
                                      "office", "craft",    "healthcare"};
constexpr const char* kAliasKeys[] = {"alt_name", "official_name", "short_name", "old_name",
                                      "loc_name"};

bool IsPlace(const OsmTags& tags) {
  for (const char* k : kPlaceKeys) {
    if (FindTag(tags, k) != nullptr) return true;
  }
  return false;
}

std::string LabelOf(const OsmTags& tags) {
  for (const char* k : kLabelKeys) {
    if (const std::string* v = FindTag(tags, k)) return std::string(k) + "=" + *v;
  }
  return "";
}

// Keys whose value names a place when it is a label people wrote, not an OSM value.
constexpr const char* kLabelValueKeys[] = {"building", "amenity", "shop",       "office",
                                           "leisure",  "tourism", "healthcare", "craft"};

bool IsProperLabel(std::string_view v) {
  return std::any_of(v.begin(), v.end(), [](char c) { return c == ' ' || (c >= 'A' && c <= 'Z'); });
}

bool NamedByLabel(const Place& p) {
  return std::any_of(std::begin(kLabelValueKeys), std::end(kLabelValueKeys),
                     [&](const char* k) { return p.named_by == k; });
}

void FillNames(const OsmTags& tags, Place* p) {
  const std::string* ref = FindTag(tags, "ref");
  for (const char* k : {"name", "name:en", "ref", "addr:housename"}) {
    if (const std::string* v = FindTag(tags, k); v != nullptr && !v->empty()) {
      p->name = *v;
      p->named_by = k;
      break;
    }
  }
  if (p->name.empty()) {
    for (const char* k : kLabelValueKeys) {
      if (const std::string* v = FindTag(tags, k); v != nullptr && IsProperLabel(*v)) {
        p->name = *v;
        p->named_by = k;
        break;
      }
    }
  }
  if (ref != nullptr && p->named_by != "ref") p->aliases.push_back(*ref);
  for (const char* k : kAliasKeys) {
    if (const std::string* v = FindTag(tags, k)) p->aliases.push_back(*v);
  }
  for (const auto& [k, v] : tags) {
    if (k.rfind("name:", 0) == 0 && v != p->name) p->aliases.push_back(v);
  }
  p->label = LabelOf(tags);
}

// Approximate ground distance between two WGS84 points, m (equirectangular; places are close).
double DistanceM(const Place& a, const Place& b) {
  constexpr double kMPerDeg = 111'195.0;
  const double dy = (a.lat_deg - b.lat_deg) * kMPerDeg;
  const double dx = (a.lon_deg - b.lon_deg) * kMPerDeg *
                    std::cos(0.5 * (a.lat_deg + b.lat_deg) * 3.14159265358979323846 / 180.0);
  return std::hypot(dx, dy);
}

int EntranceRank(const OsmTags& tags) {
  const std::string* e = FindTag(tags, "entrance");
  if (e == nullptr || *e == "emergency" || *e == "no") return -1;
  if (*e == "main") return 0;
  if (*e == "yes") return 1;
  return 2;
}

// Anchor of a way from its resolved nodes (consecutive duplicates allowed).
void WayAnchor(const OsmMap& map, const OsmWay& way, Place* p) {
  std::vector<const OsmNode*> nodes;
  for (std::int64_t id : way.node_ids) {
    if (const OsmNode* n = map.FindNode(id)) nodes.push_back(n);
  }
  if (nodes.empty()) return;
  // A closed highway (a roundabout) is a line unless tagged area=yes.
  const std::string* area = FindTag(way.tags, "area");
  const bool line_type =
      FindTag(way.tags, "highway") != nullptr || FindTag(way.tags, "barrier") != nullptr;
  const bool closed = nodes.size() >= 4 && way.node_ids.front() == way.node_ids.back() &&
                      (!line_type || (area != nullptr && *area == "yes"));
  if (closed) {
    int best = 99;
    for (const OsmNode* n : nodes) {
      const int rank = EntranceRank(n->tags);
      if (rank >= 0 && rank < best) {
        best = rank;
        p->lat_deg = n->lat_deg;
        p->lon_deg = n->lon_deg;
        p->at_entrance = true;
      }
    }
    if (p->at_entrance) return;
    // Polygon centroid in a local equirectangular frame around the first node (metres scale
    // cancels; only the cos(lat) aspect matters).
    const double lat0 = nodes[0]->lat_deg;
    const double lon0 = nodes[0]->lon_deg;
    const double k = std::cos(lat0 * 3.14159265358979323846 / 180.0);
    double a2 = 0.0, cx = 0.0, cy = 0.0;
    for (std::size_t i = 0; i + 1 < nodes.size(); ++i) {
      const double x0 = (nodes[i]->lon_deg - lon0) * k, y0 = nodes[i]->lat_deg - lat0;
      const double x1 = (nodes[i + 1]->lon_deg - lon0) * k, y1 = nodes[i + 1]->lat_deg - lat0;
      const double c = x0 * y1 - x1 * y0;
      a2 += c;
      cx += (x0 + x1) * c;
      cy += (y0 + y1) * c;
    }
    if (std::abs(a2) > 1e-18) {
      p->lon_deg = lon0 + cx / (3.0 * a2) / k;
      p->lat_deg = lat0 + cy / (3.0 * a2);
      return;
    }
  }
  // Halfway along the way.
  if (nodes.size() == 1) {
    p->lat_deg = nodes[0]->lat_deg;
    p->lon_deg = nodes[0]->lon_deg;
    return;
  }
  const double k = std::cos(nodes[0]->lat_deg * 3.14159265358979323846 / 180.0);
  std::vector<double> step(nodes.size(), 0.0);
  double total = 0.0;
  for (std::size_t i = 1; i < nodes.size(); ++i) {
    step[i] = std::hypot((nodes[i]->lon_deg - nodes[i - 1]->lon_deg) * k,
                         nodes[i]->lat_deg - nodes[i - 1]->lat_deg);
    total += step[i];
  }
  double walked = 0.0;
  for (std::size_t i = 1; i < nodes.size(); ++i) {
    if (walked + step[i] < 0.5 * total || step[i] <= 0.0) {
      walked += step[i];
      continue;
    }
    const double t = std::clamp((0.5 * total - walked) / step[i], 0.0, 1.0);
    p->lat_deg = nodes[i - 1]->lat_deg + t * (nodes[i]->lat_deg - nodes[i - 1]->lat_deg);
    p->lon_deg = nodes[i - 1]->lon_deg + t * (nodes[i]->lon_deg - nodes[i - 1]->lon_deg);
    return;
  }
  p->lat_deg = nodes[0]->lat_deg;  // every step has zero length
  p->lon_deg = nodes[0]->lon_deg;
}

int TypeOrder(OsmType t) { return t == OsmType::kNode ? 1 : 0; }

}  // namespace

std::string FoldName(std::string_view s) {
  std::string out;
  out.reserve(s.size());
  bool space = false;
  for (const char c : s) {
    if (c == ' ' || c == '\t' || c == '\n' || c == '\r') {
      space = !out.empty();
      continue;
    }
    if (space) out.push_back(' ');
    space = false;
    out.push_back(c >= 'A' && c <= 'Z' ? static_cast<char>(c - 'A' + 'a') : c);
  }
  return out;
}

int EditDistance(std::string_view a, std::string_view b) {
  std::vector<int> row(b.size() + 1);
  std::iota(row.begin(), row.end(), 0);
  for (std::size_t i = 1; i <= a.size(); ++i) {
    int diag = row[0];
    row[0] = static_cast<int>(i);
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const int up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

core::Status PlaceIndex::Options::Validate() const {
  if (max_suggestions < 1 || max_suggestions > 100) {
    return core::InvalidArgumentError("places: max_suggestions must be in [1, 100]");
  }
  if (!(max_edit_ratio >= 0.0 && max_edit_ratio <= 1.0)) {
    return core::InvalidArgumentError("places: max_edit_ratio must be in [0, 1]");
  }
  if (min_edits < 0 || min_edits > 10) {
    return core::InvalidArgumentError("places: min_edits must be in [0, 10]");
  }
  if (!(label_merge_radius_m >= 0.0 && label_merge_radius_m <= 1000.0)) {
    return core::InvalidArgumentError("places: label_merge_radius_m must be in [0, 1000]");
  }
  return core::Status::Ok();
}

core::StatusOr<PlaceIndex> PlaceIndex::Build(const OsmMap& map, const Options& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  PlaceIndex index;
  index.options_ = options;
  for (const OsmNode& n : map.nodes) {
    if (n.tags.empty() || !IsPlace(n.tags)) continue;
    Place p;
    FillNames(n.tags, &p);
    p.osm_type = OsmType::kNode;
    p.osm_id = n.id;
    p.lat_deg = n.lat_deg;
    p.lon_deg = n.lon_deg;
    index.places_.push_back(std::move(p));
  }
  std::unordered_map<std::int64_t, const OsmWay*> way_of;
  for (const OsmWay& w : map.ways) {
    way_of[w.id] = &w;
    if (!IsPlace(w.tags)) continue;
    Place p;
    FillNames(w.tags, &p);
    p.osm_type = OsmType::kWay;
    p.osm_id = w.id;
    p.lat_deg = std::nan("");
    WayAnchor(map, w, &p);
    if (std::isnan(p.lat_deg)) continue;  // none of its nodes is in the file
    index.places_.push_back(std::move(p));
  }
  for (const OsmRelation& r : map.relations) {
    if (!IsPlace(r.tags)) continue;
    double lat = 0.0, lon = 0.0;
    int count = 0;
    for (const OsmMember& m : r.members) {
      if (m.type == OsmType::kNode) {
        if (const OsmNode* n = map.FindNode(m.ref)) {
          lat += n->lat_deg;
          lon += n->lon_deg;
          ++count;
        }
      } else if (m.type == OsmType::kWay && m.role != "inner") {
        const auto it = way_of.find(m.ref);
        if (it == way_of.end()) continue;
        const std::vector<std::int64_t>& ids = it->second->node_ids;
        const bool ring = ids.size() > 1 && ids.front() == ids.back();
        for (std::size_t k = 0; k + (ring ? 1 : 0) < ids.size(); ++k) {
          if (const OsmNode* n = map.FindNode(ids[k])) {
            lat += n->lat_deg;
            lon += n->lon_deg;
            ++count;
          }
        }
      }
    }
    if (count == 0) continue;
    Place p;
    FillNames(r.tags, &p);
    p.osm_type = OsmType::kRelation;
    p.osm_id = r.id;
    p.lat_deg = lat / count;
    p.lon_deg = lon / count;
    index.places_.push_back(std::move(p));
  }
  std::stable_sort(index.places_.begin(), index.places_.end(), [](const Place& a, const Place& b) {
    if (a.name.empty() != b.name.empty()) return !a.name.empty();
    if (a.name != b.name) return a.name < b.name;
    if (TypeOrder(a.osm_type) != TypeOrder(b.osm_type)) {
      return TypeOrder(a.osm_type) < TypeOrder(b.osm_type);
    }
    return a.osm_id < b.osm_id;
  });
  // A label drawn several times a few metres apart is one place (the first, best-ranked).
  if (options.label_merge_radius_m > 0.0) {
    std::vector<Place> kept;
    kept.reserve(index.places_.size());
    std::unordered_map<std::string, std::vector<std::size_t>> by_label;  // folded -> kept
    for (Place& p : index.places_) {
      if (NamedByLabel(p)) {
        std::vector<std::size_t>& same = by_label[FoldName(p.name)];
        if (std::any_of(same.begin(), same.end(), [&](std::size_t k) {
              return DistanceM(kept[k], p) <= options.label_merge_radius_m;
            })) {
          continue;
        }
        same.push_back(kept.size());
      }
      kept.push_back(std::move(p));
    }
    index.places_ = std::move(kept);
  }
  for (std::size_t i = 0; i < index.places_.size(); ++i) {
    const Place& p = index.places_[i];
    const auto id = static_cast<std::int32_t>(i);
    if (!p.name.empty()) index.keys_.push_back({FoldName(p.name), id, false});
    for (const std::string& a : p.aliases) index.keys_.push_back({FoldName(a), id, false});
    index.keys_.push_back(
        {std::string(OsmTypeName(p.osm_type)) + "/" + std::to_string(p.osm_id), id, true});
  }
  std::stable_sort(index.keys_.begin(), index.keys_.end(),
                   [](const Key& a, const Key& b) { return a.folded < b.folded; });
  return index;
}

std::vector<const Place*> PlaceIndex::Find(std::string_view query) const {
  const std::string q = FoldName(query);
  std::vector<const Place*> out;
  if (q.empty()) return out;
  auto it = std::lower_bound(keys_.begin(), keys_.end(), q,
                             [](const Key& k, const std::string& v) { return k.folded < v; });
  std::vector<std::int32_t> ids;
  for (; it != keys_.end() && it->folded == q; ++it) ids.push_back(it->place);
  std::sort(ids.begin(), ids.end());  // the places' order is best first
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  for (std::int32_t i : ids) out.push_back(&places_[static_cast<std::size_t>(i)]);
  return out;
}

std::vector<std::string> PlaceIndex::Suggest(std::string_view query) const {
  const std::string q = FoldName(query);
  std::vector<std::string> out;
  if (q.empty()) return out;
  const int budget = std::max(options_.min_edits, static_cast<int>(options_.max_edit_ratio *
                                                                   static_cast<double>(q.size())));
  struct Candidate {
    int score;
    std::string name;
  };
  std::vector<Candidate> found;
  for (const Key& k : keys_) {
    const Place& p = places_[static_cast<std::size_t>(k.place)];
    if (p.name.empty() || k.is_id) continue;
    int score = EditDistance(q, k.folded);
    if (score > budget) {
      if (k.folded.find(q) == std::string::npos && q.find(k.folded) == std::string::npos) continue;
      score = budget + 1;  // a substring: after the close spellings
    }
    found.push_back({score, p.name});
  }
  std::stable_sort(found.begin(), found.end(),
                   [](const Candidate& a, const Candidate& b) { return a.score < b.score; });
  for (const Candidate& c : found) {
    if (std::find(out.begin(), out.end(), c.name) != out.end()) continue;
    out.push_back(c.name);
    if (static_cast<int>(out.size()) >= options_.max_suggestions) break;
  }
  return out;
}

core::StatusOr<const Place*> PlaceIndex::Resolve(std::string_view query) const {
  const std::vector<const Place*> found = Find(query);
  if (!found.empty()) return found.front();
  std::string msg = "unknown place '" + std::string(query) + "'";
  const std::vector<std::string> s = Suggest(query);
  if (s.empty()) {
    msg += "; no close match (autopilot places lists them)";
  } else {
    msg += "; did you mean: ";
    for (std::size_t i = 0; i < s.size(); ++i) msg += (i > 0 ? ", " : "") + s[i];
    msg += "?";
  }
  return core::NotFoundError(msg);
}

}  // namespace autopilot::mapping
