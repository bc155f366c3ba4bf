// Reads the OSM text with libosmium and turns it into the World's static geometry and index.

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <limits>
#include <osmium/handler.hpp>
#include <osmium/io/any_input.hpp>
#include <osmium/visitor.hpp>
#include <unordered_set>

#include "world_static.hpp"

namespace autopilot::sim {
namespace {

using Tags = std::vector<std::pair<std::string, std::string>>;

const std::string* FindTag(const Tags& tags, std::string_view key) {
  for (const auto& [k, v] : tags) {
    if (k == key) return &v;
  }
  return nullptr;
}

Tags CopyTags(const osmium::TagList& list) {
  Tags tags;
  for (const osmium::Tag& t : list) tags.emplace_back(t.key(), t.value());
  return tags;
}

// libosmium reports JOSM's deleted objects as ordinary ones, so their ids are taken from the
// start tags: <node|way|relation ... id='..' ... action='delete' ...>.
struct DeletedIds {
  std::unordered_set<std::int64_t> nodes;
  std::unordered_set<std::int64_t> ways;
  int relations = 0;
};

DeletedIds ScanJosmDeleted(std::string_view xml) {
  DeletedIds out;
  std::size_t pos = 0;
  while ((pos = xml.find('<', pos)) != std::string_view::npos) {
    ++pos;
    int type = -1;
    for (const auto& [name, t] :
         {std::pair<std::string_view, int>{"node", 0}, {"way", 1}, {"relation", 2}}) {
      if (xml.substr(pos, name.size()) == name && pos + name.size() < xml.size() &&
          (xml[pos + name.size()] == ' ' || xml[pos + name.size()] == '\t' ||
           xml[pos + name.size()] == '\n' || xml[pos + name.size()] == '\r')) {
        type = t;
        pos += name.size();
        break;
      }
    }
    if (type < 0) continue;
    const std::size_t end = xml.find('>', pos);
    if (end == std::string_view::npos) break;
    const std::string_view tag = xml.substr(pos, end - pos);
    std::string_view id;
    bool deleted = false;
    std::size_t i = 0;
    while (i < tag.size()) {
      const std::size_t eq = tag.find('=', i);
      if (eq == std::string_view::npos || eq + 1 >= tag.size()) break;
      std::size_t name_begin = tag.find_last_of(" \t\r\n", eq);
      name_begin = name_begin == std::string_view::npos ? 0 : name_begin + 1;
      const std::string_view name = tag.substr(name_begin, eq - name_begin);
      const char quote = tag[eq + 1];
      if (quote != '\'' && quote != '"') break;
      const std::size_t close = tag.find(quote, eq + 2);
      if (close == std::string_view::npos) break;
      const std::string_view value = tag.substr(eq + 2, close - eq - 2);
      if (name == "id") id = value;
      if (name == "action" && value == "delete") deleted = true;
      i = close + 1;
    }
    pos = end;
    if (!deleted) continue;
    if (type == 2) {
      ++out.relations;
      continue;
    }
    const std::string id_text(id);
    char* parse_end = nullptr;
    const long long v = std::strtoll(id_text.c_str(), &parse_end, 10);
    if (id_text.empty() || parse_end == nullptr || *parse_end != '\0') continue;
    (type == 0 ? out.nodes : out.ways).insert(static_cast<std::int64_t>(v));
  }
  return out;
}

struct RawNode {
  Point2 p;
  Tags tags;
  bool has_tags = false;
};
struct RawWay {
  std::vector<std::int64_t> refs;
  Tags tags;
};

class Collector : public osmium::handler::Handler {
 public:
  Collector(const GeographicLib::LocalCartesian& frame, const DeletedIds& deleted,
            WorldStats* stats)
      : frame_(frame), deleted_(deleted), stats_(stats) {}

  void node(const osmium::Node& n) {
    if (!n.visible() || deleted_.nodes.count(n.id()) != 0) {
      ++stats_->deleted_objects;
      return;
    }
    if (!n.location().valid()) return;  // refs to it count as missing
    double x = 0.0;
    double y = 0.0;
    double z = 0.0;
    frame_.Forward(n.location().lat(), n.location().lon(), frame_.HeightOrigin(), x, y, z);
    RawNode raw;
    raw.p = {x, y};
    raw.has_tags = !n.tags().empty();
    if (raw.has_tags) {
      raw.tags = CopyTags(n.tags());
      tagged_order.push_back(n.id());
    }
    nodes[n.id()] = std::move(raw);
  }

  void way(const osmium::Way& w) {
    if (!w.visible() || deleted_.ways.count(w.id()) != 0) {
      ++stats_->deleted_objects;
      return;
    }
    RawWay raw;
    for (const osmium::NodeRef& r : w.nodes()) raw.refs.push_back(r.ref());
    raw.tags = CopyTags(w.tags());
    ways.push_back(std::move(raw));
  }

  std::unordered_map<std::int64_t, RawNode> nodes;
  std::vector<std::int64_t> tagged_order;
  std::vector<RawWay> ways;

 private:
  const GeographicLib::LocalCartesian& frame_;
  const DeletedIds& deleted_;
  WorldStats* stats_;
};

double ParseMetres(const std::string* text) {
  if (text == nullptr || text->empty()) return 0.0;
  char* end = nullptr;
  const double v = std::strtod(text->c_str(), &end);
  if (end == text->c_str() || !std::isfinite(v) || v <= 0.0 || v > 1000.0) return 0.0;
  return v;
}

double BuildingHeight(const Tags& tags, const World::Options& o) {
  const double height_m = ParseMetres(FindTag(tags, "height"));
  if (height_m > 0.0) return height_m;
  const double levels = ParseMetres(FindTag(tags, "building:levels"));
  if (levels > 0.0) return levels * o.building_level_height_m;
  return o.building_default_height_m;
}

Point2 Centroid(const std::vector<Point2>& ring) {
  const double area = SignedArea(ring);
  Point2 c;
  if (std::abs(area) < 1e-9) {
    for (const Point2& p : ring) c = Add(c, p);
    return Scale(c, 1.0 / static_cast<double>(ring.size()));
  }
  for (std::size_t i = 0; i < ring.size(); ++i) {
    const Point2 a = ring[i];
    const Point2 b = ring[(i + 1) % ring.size()];
    const double k = Cross(a, b);
    c = Add(c, Scale(Add(a, b), k));
  }
  return Scale(c, 1.0 / (6.0 * area));
}

std::string PlaceKind(const Tags& tags) {
  for (const char* key : {"amenity", "leisure", "building", "barrier", "highway", "shop", "office",
                          "tourism", "landuse", "entrance", "natural"}) {
    if (const std::string* v = FindTag(tags, key)) return std::string(key) + "=" + *v;
  }
  return "name";
}

void AddPlace(World::Static* s, Place place) {
  const std::string key = ToLower(place.name);
  if (s->place_by_lower_name.count(key) != 0) {
    ++s->stats.duplicate_place_names;
    return;
  }
  s->place_by_lower_name[key] = static_cast<int>(s->places.size());
  s->places.push_back(std::move(place));
}

}  // namespace

core::StatusOr<std::shared_ptr<World::Static>> BuildStatic(std::string_view xml,
                                                           const World::Options& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  if (static_cast<std::int64_t>(xml.size()) > options.max_file_bytes) {
    return core::InvalidArgumentError("OSM text of " + std::to_string(xml.size()) +
                                      " bytes exceeds max_file_bytes");
  }
  auto s = std::make_shared<World::Static>();
  s->options = options;
  s->frame.Reset(options.origin.lat_deg, options.origin.lon_deg, options.origin.alt_m);

  const DeletedIds deleted = ScanJosmDeleted(xml);
  s->stats.deleted_objects += deleted.relations;
  Collector collector(s->frame, deleted, &s->stats);
  try {
    osmium::io::File file(xml.data(), xml.size(), "osm");
    osmium::io::Reader reader(file, osmium::osm_entity_bits::node | osmium::osm_entity_bits::way);
    osmium::apply(reader, collector);
    reader.close();
  } catch (const std::exception& e) {
    return core::InvalidArgumentError(std::string("OSM parse error: ") + e.what());
  }

  Point2 lo{std::numeric_limits<double>::max(), std::numeric_limits<double>::max()};
  Point2 hi{-lo.x_m, -lo.y_m};
  auto extend = [&](Point2 p) {
    lo = {std::min(lo.x_m, p.x_m), std::min(lo.y_m, p.y_m)};
    hi = {std::max(hi.x_m, p.x_m), std::max(hi.y_m, p.y_m)};
  };

  const auto inside = [&](const Point2& p) {
    return options.extent_m <= 0.0 ||
           (std::abs(p.x_m) <= options.extent_m && std::abs(p.y_m) <= options.extent_m);
  };
  // Each way, resolved (a missing node splits nothing, it is dropped and counted) and cut to the
  // extent: an open way into its runs inside, an area that crosses the edge left out.
  struct Piece {
    const RawWay* way;
    std::vector<Point2> pts;
    std::vector<std::int64_t> ids;
    bool closed;
  };
  std::vector<Piece> pieces;
  for (const RawWay& way : collector.ways) {
    Piece all{&way, {}, {}, false};
    for (std::int64_t ref : way.refs) {
      auto it = collector.nodes.find(ref);
      if (it == collector.nodes.end()) {
        ++s->stats.missing_node_refs;
        continue;
      }
      if (!all.ids.empty() && all.ids.back() == ref) continue;
      all.pts.push_back(it->second.p);
      all.ids.push_back(ref);
    }
    all.closed = way.refs.size() >= 4 && way.refs.front() == way.refs.back() &&
                 all.ids.size() >= 4 && all.ids.front() == all.ids.back();
    if (std::all_of(all.pts.begin(), all.pts.end(), inside)) {
      pieces.push_back(std::move(all));
      continue;
    }
    ++s->stats.cut_ways;
    if (all.closed) continue;
    Piece run{&way, {}, {}, false};
    for (std::size_t i = 0; i <= all.pts.size(); ++i) {
      if (i < all.pts.size() && inside(all.pts[i])) {
        run.pts.push_back(all.pts[i]);
        run.ids.push_back(all.ids[i]);
        continue;
      }
      if (run.pts.size() >= 2) pieces.push_back(run);
      run.pts.clear();
      run.ids.clear();
    }
  }

  std::unordered_map<std::int64_t, int> vertex_of_node;
  for (Piece& piece : pieces) {
    const RawWay& way = *piece.way;
    const std::vector<Point2>& pts = piece.pts;
    const std::vector<std::int64_t>& ids = piece.ids;
    const bool closed = piece.closed;
    const std::string* highway = FindTag(way.tags, "highway");
    const std::string* building = FindTag(way.tags, "building");
    const std::string* amenity = FindTag(way.tags, "amenity");
    const std::string* name = FindTag(way.tags, "name");
    if (pts.size() < 2) {
      ++s->stats.skipped_ways;
      continue;
    }
    for (const Point2& p : pts) extend(p);

    if (highway != nullptr) {
      ++s->stats.highway_ways;
      const int way_index = static_cast<int>(s->way_types.size());
      s->way_types.push_back(*highway);
      auto width = options.way_width_m.find(*highway);
      if (width == options.way_width_m.end() || width->second <= 0.0) {
        ++s->stats.undrivable_ways;
        continue;
      }
      const double hw = 0.5 * width->second;
      for (std::size_t i = 0; i + 1 < pts.size(); ++i) {
        const double len = Norm(Sub(pts[i + 1], pts[i]));
        if (!(len > 1e-6)) continue;
        s->segments.push_back({pts[i], pts[i + 1], hw, way_index});
        s->stats.highway_length_m += len;
        int v[2];
        for (int k = 0; k < 2; ++k) {
          const std::size_t idx = i + static_cast<std::size_t>(k);
          auto [it, inserted] =
              vertex_of_node.emplace(ids[idx], static_cast<int>(s->walk_vertices.size()));
          if (inserted) s->walk_vertices.push_back({pts[idx], {}});
          v[k] = it->second;
        }
        const int e = static_cast<int>(s->walk_edges.size());
        s->walk_edges.push_back({v[0], v[1], hw, len});
        s->walk_vertices[static_cast<std::size_t>(v[0])].edges.push_back(e);
        s->walk_vertices[static_cast<std::size_t>(v[1])].edges.push_back(e);
      }
      continue;  // named roads are not places
    }

    std::vector<Point2> ring;
    if (closed) {
      ring.assign(pts.begin(), pts.end() - 1);
      if (SignedArea(ring) < 0.0) std::reverse(ring.begin(), ring.end());
    }
    if (building != nullptr && *building != "no") {
      if (!closed) {
        ++s->stats.skipped_ways;
      } else {
        Solid solid;
        solid.kind = HitKind::kBuilding;
        solid.ring = ring;
        solid.height_m = BuildingHeight(way.tags, options);
        solid.name = name != nullptr ? *name : "";
        s->max_building_height_m = std::max(s->max_building_height_m, solid.height_m);
        s->solids.push_back(std::move(solid));
        ++s->stats.buildings;
      }
    }
    if (amenity != nullptr && *amenity == "parking" && closed) {
      const std::string* parking = FindTag(way.tags, "parking");
      if (parking == nullptr || *parking == "surface") {
        s->drivable_areas.push_back(ring);
        ++s->stats.drivable_areas;
      }
    }
    if (name != nullptr && !name->empty()) {
      Place place;
      place.name = *name;
      place.kind = PlaceKind(way.tags);
      place.position = closed ? Centroid(ring) : pts[pts.size() / 2];
      int best = 0;
      for (std::size_t i = 0; i < ids.size(); ++i) {
        const RawNode& n = collector.nodes.at(ids[i]);
        const std::string* entrance = FindTag(n.tags, "entrance");
        if (entrance == nullptr) continue;
        const int rank = *entrance == "main" ? 2 : 1;
        if (rank > best) {
          best = rank;
          place.entrance = n.p;
        }
      }
      AddPlace(s.get(), std::move(place));
    }
  }

  for (std::int64_t id : collector.tagged_order) {
    const RawNode& n = collector.nodes.at(id);
    const std::string* name = FindTag(n.tags, "name");
    if (name == nullptr || name->empty() || !inside(n.p)) continue;
    extend(n.p);
    Place place;
    place.name = *name;
    place.kind = PlaceKind(n.tags);
    place.position = n.p;
    AddPlace(s.get(), std::move(place));
  }
  s->stats.drivable_segments = static_cast<int>(s->segments.size());
  s->stats.places = static_cast<int>(s->places.size());

  if (lo.x_m > hi.x_m) lo = hi = Point2{};  // nothing usable: an empty world
  const double margin_m = 10.0 + options.grid_cell_m;
  GridShape& g = s->grid;
  g.cell_m = options.grid_cell_m;
  g.origin_x_m = lo.x_m - margin_m;
  g.origin_y_m = lo.y_m - margin_m;
  const double nx = std::ceil((hi.x_m - lo.x_m + 2.0 * margin_m) / g.cell_m);
  const double ny = std::ceil((hi.y_m - lo.y_m + 2.0 * margin_m) / g.cell_m);
  constexpr double kMaxCells = 4e6;  // 8 km x 8 km at 4 m: bounds memory on bad input
  if (nx * ny > kMaxCells) {
    return core::InvalidArgumentError(
        "map spans " + std::to_string(hi.x_m - lo.x_m) + " m x " + std::to_string(hi.y_m - lo.y_m) +
        " m: too large an index for grid_cell_m = " + std::to_string(g.cell_m));
  }
  g.nx = static_cast<int>(nx);
  g.ny = static_cast<int>(ny);

  double total = 0.0;
  for (const WalkEdge& e : s->walk_edges) {
    total += e.length_m;
    s->walk_edge_cumulative_m.push_back(total);
  }
  return s;
}

namespace {

// Calls f(cell) for every cell whose box the rectangle [lo, hi] touches.
template <class F>
void ForCellsInBox(const GridShape& g, Point2 lo, Point2 hi, F&& f) {
  const int x0 = std::max(0, static_cast<int>(std::floor((lo.x_m - g.origin_x_m) / g.cell_m)));
  const int y0 = std::max(0, static_cast<int>(std::floor((lo.y_m - g.origin_y_m) / g.cell_m)));
  const int x1 =
      std::min(g.nx - 1, static_cast<int>(std::floor((hi.x_m - g.origin_x_m) / g.cell_m)));
  const int y1 =
      std::min(g.ny - 1, static_cast<int>(std::floor((hi.y_m - g.origin_y_m) / g.cell_m)));
  for (int iy = y0; iy <= y1; ++iy) {
    for (int ix = x0; ix <= x1; ++ix) f(ix, iy);
  }
}

Point2 CellCentre(const GridShape& g, int ix, int iy) {
  return {g.origin_x_m + (ix + 0.5) * g.cell_m, g.origin_y_m + (iy + 0.5) * g.cell_m};
}

void BoxOf(const std::vector<Point2>& ring, Point2* lo, Point2* hi) {
  *lo = *hi = ring.front();
  for (const Point2& p : ring) {
    *lo = {std::min(lo->x_m, p.x_m), std::min(lo->y_m, p.y_m)};
    *hi = {std::max(hi->x_m, p.x_m), std::max(hi->y_m, p.y_m)};
  }
}

}  // namespace

void BuildIndex(World::Static* s) {
  const GridShape& g = s->grid;
  const double half_diag_m = 0.5 * std::sqrt(2.0) * g.cell_m;

  std::vector<std::pair<int, SegmentItem>> seg_pairs;
  for (const DrivableSegment& seg : s->segments) {
    const double r = seg.half_width_m;
    const Point2 lo{std::min(seg.a.x_m, seg.b.x_m) - r, std::min(seg.a.y_m, seg.b.y_m) - r};
    const Point2 hi{std::max(seg.a.x_m, seg.b.x_m) + r, std::max(seg.a.y_m, seg.b.y_m) + r};
    const double reach = r + half_diag_m;
    ForCellsInBox(g, lo, hi, [&](int ix, int iy) {
      if (PointSegmentDistanceSq(CellCentre(g, ix, iy), seg.a, seg.b) <= reach * reach) {
        seg_pairs.emplace_back(g.Index(ix, iy), SegmentItem{seg.a, seg.b, r * r});
      }
    });
  }
  s->drivable_cells.Build(g, std::move(seg_pairs));

  std::vector<std::pair<int, int>> area_pairs;
  for (std::size_t i = 0; i < s->drivable_areas.size(); ++i) {
    Point2 lo;
    Point2 hi;
    BoxOf(s->drivable_areas[i], &lo, &hi);
    ForCellsInBox(g, lo, hi, [&](int ix, int iy) {
      area_pairs.emplace_back(g.Index(ix, iy), static_cast<int>(i));
    });
  }
  s->drivable_area_cells.Build(g, std::move(area_pairs));

  std::vector<std::pair<int, EdgeItem>> edge_pairs;
  std::vector<std::pair<int, int>> solid_pairs;
  for (std::size_t i = 0; i < s->solids.size(); ++i) {
    const Solid& solid = s->solids[i];
    Point2 lo;
    Point2 hi;
    BoxOf(solid.ring, &lo, &hi);
    ForCellsInBox(g, lo, hi, [&](int ix, int iy) {
      solid_pairs.emplace_back(g.Index(ix, iy), static_cast<int>(i));
    });
    for (std::size_t k = 0; k < solid.ring.size(); ++k) {
      const Point2 a = solid.ring[k];
      const Point2 b = solid.ring[(k + 1) % solid.ring.size()];
      const EdgeItem item{a, b, solid.height_m, static_cast<int>(i),
                          solid.kind == HitKind::kBuilding};
      ForCellsInBox(
          g, {std::min(a.x_m, b.x_m), std::min(a.y_m, b.y_m)},
          {std::max(a.x_m, b.x_m), std::max(a.y_m, b.y_m)}, [&](int ix, int iy) {
            if (PointSegmentDistanceSq(CellCentre(g, ix, iy), a, b) <= half_diag_m * half_diag_m) {
              edge_pairs.emplace_back(g.Index(ix, iy), item);
            }
          });
    }
  }
  s->edge_cells.Build(g, std::move(edge_pairs));
  s->solid_cells.Build(g, std::move(solid_pairs));

  std::vector<std::pair<int, CircleItem>> bin_pairs;
  for (std::size_t i = 0; i < s->bins.size(); ++i) {
    const Circle& c = s->bins[i];
    const Point2 r{c.radius_m, c.radius_m};
    ForCellsInBox(g, Sub(c.centre, r), Add(c.centre, r), [&](int ix, int iy) {
      bin_pairs.emplace_back(g.Index(ix, iy),
                             CircleItem{c.centre, c.radius_m, c.height_m, static_cast<int>(i)});
    });
  }
  s->bin_cells.Build(g, std::move(bin_pairs));
}

}  // namespace autopilot::sim
