#pragma once
// LCM type definitions read at run time: the project's .lcm files (embedded in the binary) are
// parsed into their structs, so any logged message can be decoded to JSON by its fingerprint and
// each type described as a JSON Schema, without a hand-written converter per type. This is what
// `autopilot export mcap` writes, and what a viewer that does not speak LCM (Foxglove,
// PlotJuggler) reads.
//
// Fingerprints are computed as lcm-gen computes them (a hash of the member names, primitive type
// names and array dimensions, plus the nested types' fingerprints), so a message encoded by the
// generated C++ classes is recognised by its first 8 bytes.
//
// Edges: Parse() refuses a definition it cannot read or a member of an unknown type
// (InvalidArgument, naming the file and line). Decode() refuses bytes of an unknown fingerprint,
// a truncated or overlong message, or a negative array length (InvalidArgument); it never reads
// past the buffer. int64 values go to JSON as integers (exact); float and double as numbers.

#include <json/value.h>

#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "autopilot/core/status.hpp"

namespace autopilot::telemetry {

struct LcmDimension {
  bool variable = false;    // sized by a member of the struct (declared before the array)
  std::int64_t size = 0;    // fixed size when !variable
  std::string size_member;  // the member that holds the size when variable
  std::string text;         // as written ("num_samples", "9"): part of the fingerprint
};

struct LcmMember {
  std::string name;
  std::string type;  // a primitive ("int32_t", "float", "string", ...) or a struct's full name
  bool primitive = true;
  std::vector<LcmDimension> dimensions;  // none for a scalar
  std::string comment;                   // the `//` comment on the member's line, if any
};

struct LcmStruct {
  std::string full_name;  // "package.name"
  std::vector<LcmMember> members;
  std::string comment;        // the `//` comment lines just before the struct
  std::uint64_t fingerprint;  // as lcm-gen's getHash()
};

// RFC 4648 base64 (with padding), as JSON carries byte arrays and Foxglove images.
std::string Base64(std::span<const std::uint8_t> bytes);

class LcmTypes {
 public:
  // (file name, text) pairs, in any order: a struct may use one defined in another file.
  static core::StatusOr<LcmTypes> Parse(
      const std::vector<std::pair<std::string, std::string>>& files);
  // The project's own types (src/msgs), parsed once.
  static const LcmTypes& Project();

  const LcmStruct* Find(const std::string& full_name) const;
  const LcmStruct* FindByFingerprint(std::uint64_t fingerprint) const;
  std::vector<std::string> Names() const;  // sorted

  // An encoded message (fingerprint first) to a JSON object of its members; *type (optional)
  // gets its struct.
  core::StatusOr<Json::Value> Decode(std::span<const std::uint8_t> bytes,
                                     const LcmStruct** type = nullptr) const;
  // The JSON Schema (draft 2020-12) of a struct's JSON form, nested structs inline.
  Json::Value JsonSchema(const LcmStruct& type) const;

 private:
  std::map<std::string, LcmStruct> structs_;
  std::map<std::uint64_t, std::string> by_fingerprint_;
};

}  // namespace autopilot::telemetry
