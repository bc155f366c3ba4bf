#pragma once
// Named destinations of an OSM map: every node, way or relation with a name or another label
// (ref, building, amenity, shop, entrance, tourism, leisure, office, craft, healthcare), with the
// point a delivery goes to, searchable by name case-insensitively, with close-match suggestions
// (Levenshtein distance) for names the map does not have.
//
// Anchor (the delivery point): a node's location; for a closed way (an area) its best-ranked
// entrance node (entrance=main, then yes, then any other but emergency), else its area centroid;
// for an open way (a street) the point halfway along it; for a relation the mean of its member
// ways' and nodes' positions.
//
// Units: WGS84 degrees. Thread safety: a built PlaceIndex is immutable; const calls may run
// concurrently.
//
// Naming (the first rule that applies; `named_by` says which): name, name:en, ref,
// addr:housename, else a label: the value of building, amenity, shop, office, leisure, tourism,
// healthcare or craft when it is a proper label rather than an OSM value (it has an upper-case
// letter or a space: `building=Main Gate`, `building=HB4`, not `building=university`). Elements
// named by the same label within label_merge_radius_m of each other (a label drawn two or three
// times) are one place: the first of them (areas and ways before nodes, then by id).
//
// Search: a query matches a place whose name, alt_name, official_name, short_name, old_name,
// loc_name, name:<lang> or ref equals it after trimming, collapsing white space and ASCII case
// folding (bytes outside ASCII compare as they are), or that is named by "node/ID", "way/ID" or
// "relation/ID". Several places may share a name: Find returns all, best first (areas and ways
// before nodes, then by id). Edges: an empty query matches nothing; Resolve of an unknown name is
// NotFound listing the suggestions.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/mapping/osm_map.hpp"

namespace autopilot::mapping {

struct Place {
  std::string name;   // name=*, else ref=*, else empty (a labelled but unnamed object)
  std::string label;  // what it is: "amenity=library", "building=university", "highway=service"
  // The tag that gave the name: "name", "name:en", "ref", "addr:housename", or the label's key
  // ("building" for building=Library); "" when unnamed.
  std::string named_by;
  OsmType osm_type = OsmType::kNode;
  std::int64_t osm_id = 0;
  double lat_deg = 0.0;  // the anchor (see above)
  double lon_deg = 0.0;
  bool at_entrance = false;          // the anchor is an entrance node of the area
  std::vector<std::string> aliases;  // the other names it answers to
};

class PlaceIndex {
 public:
  struct Options {
    int max_suggestions = 5;  // [1, 100]
    // Suggest names within this many edits, at least 1, scaled with the query:
    // max(min_edits, query length x max_edit_ratio). [0, 1]
    double max_edit_ratio = 0.34;
    int min_edits = 2;                   // [0, 10]
    double label_merge_radius_m = 30.0;  // [0, 1000]; 0 = never merge
    core::Status Validate() const;
  };

  static core::StatusOr<PlaceIndex> Build(const OsmMap& map, const Options& options);

  const std::vector<Place>& places() const { return places_; }
  std::vector<const Place*> Find(std::string_view query) const;
  // Names close to the query, closest first: within the edit budget, or containing the query.
  std::vector<std::string> Suggest(std::string_view query) const;
  // The best match, or NotFound "unknown place 'X'; did you mean: A, B?".
  core::StatusOr<const Place*> Resolve(std::string_view query) const;

 private:
  struct Key {
    std::string folded;
    std::int32_t place = 0;
    bool is_id = false;  // "way/123"
  };
  std::vector<Place> places_;
  std::vector<Key> keys_;  // sorted by folded
  Options options_;
};

// Lower case ASCII, trimmed, runs of white space as one space.
std::string FoldName(std::string_view s);
// Levenshtein distance of two byte strings.
int EditDistance(std::string_view a, std::string_view b);

}  // namespace autopilot::mapping
