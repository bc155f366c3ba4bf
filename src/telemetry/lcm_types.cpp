#include "autopilot/telemetry/lcm_types.hpp"

#include <algorithm>
#include <bit>
#include <cctype>
#include <cstring>
#include <functional>
#include <set>

#include "lcm_definitions.hpp"

namespace autopilot::telemetry {
namespace {

const std::set<std::string>& Primitives() {
  static const std::set<std::string> p = {"int8_t", "int16_t", "int32_t", "int64_t", "byte",
                                          "float",  "double",  "string",  "boolean"};
  return p;
}

struct Token {
  std::string text;
  int line = 0;
};

// The definition as tokens (identifiers, numbers, one-character symbols) and its `//` comments
// by line. `/* */` comments are dropped.
struct Lexed {
  std::vector<Token> tokens;
  std::map<int, std::string> comments;  // line -> comment text, trimmed
};

std::string Trimmed(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\r") - b + 1);
}

core::StatusOr<Lexed> Lex(const std::string& file, const std::string& text) {
  Lexed out;
  int line = 1;
  std::size_t i = 0;
  while (i < text.size()) {
    const char c = text[i];
    if (c == '\n') {
      ++line;
      ++i;
    } else if (std::isspace(static_cast<unsigned char>(c)) != 0) {
      ++i;
    } else if (text.compare(i, 2, "//") == 0) {
      const std::size_t end = std::min(text.find('\n', i), text.size());
      out.comments[line] = Trimmed(text.substr(i + 2, end - i - 2));
      i = end;
    } else if (text.compare(i, 2, "/*") == 0) {
      const std::size_t end = text.find("*/", i + 2);
      if (end == std::string::npos) {
        return core::InvalidArgumentError(file + ":" + std::to_string(line) +
                                          ": unterminated /* comment");
      }
      line += static_cast<int>(std::count(text.begin() + static_cast<std::ptrdiff_t>(i),
                                          text.begin() + static_cast<std::ptrdiff_t>(end), '\n'));
      i = end + 2;
    } else if (std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_' || c == '.' ||
               c == '-' || c == '+') {
      std::size_t j = i;
      while (j < text.size() && (std::isalnum(static_cast<unsigned char>(text[j])) != 0 ||
                                 text[j] == '_' || text[j] == '.' ||
                                 ((text[j] == '-' || text[j] == '+') && j == i))) {
        ++j;
      }
      out.tokens.push_back({text.substr(i, j - i), line});
      i = j;
    } else if (std::strchr("{}[];=,", c) != nullptr) {
      out.tokens.push_back({std::string(1, c), line});
      ++i;
    } else {
      return core::InvalidArgumentError(file + ":" + std::to_string(line) + ": unexpected '" +
                                        std::string(1, c) + "'");
    }
  }
  return out;
}

bool IsIdentifier(const std::string& s) {
  if (s.empty() || (std::isalpha(static_cast<unsigned char>(s[0])) == 0 && s[0] != '_'))
    return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_' || c == '.';
  });
}

// A struct as parsed, before its member types are resolved across files.
struct Parsed {
  LcmStruct s;
  std::string package;
  std::string file;
  int line = 0;
};

class Parser {
 public:
  Parser(std::string file, Lexed lexed) : file_(std::move(file)), lx_(std::move(lexed)) {}

  core::Status Run(std::vector<Parsed>* out) {
    std::string package;
    while (!AtEnd()) {
      const Token t = Next();
      if (t.text == "package") {
        const Token name = Next();
        if (!IsIdentifier(name.text)) return Error(name, "package name expected");
        package = name.text;
        if (auto s = Expect(";"); !s.ok()) return s;
      } else if (t.text == "struct") {
        Parsed p;
        p.package = package;
        p.file = file_;
        p.line = t.line;
        if (auto s = Struct(t, package, &p.s); !s.ok()) return s;
        out->push_back(std::move(p));
      } else {
        return Error(t, "'package' or 'struct' expected, not '" + t.text + "'");
      }
    }
    return core::Status::Ok();
  }

 private:
  bool AtEnd() const { return pos_ >= lx_.tokens.size(); }
  Token Next() { return AtEnd() ? Token{"", LastLine()} : lx_.tokens[pos_++]; }
  const Token& Peek() const {
    static const Token kEnd;
    return AtEnd() ? kEnd : lx_.tokens[pos_];
  }
  int LastLine() const { return lx_.tokens.empty() ? 1 : lx_.tokens.back().line; }
  core::Status Error(const Token& at, const std::string& what) const {
    return core::InvalidArgumentError(file_ + ":" + std::to_string(at.line) + ": " + what);
  }
  core::Status Expect(const std::string& text) {
    const Token t = Next();
    if (t.text != text) {
      return Error(t, "'" + text + "' expected" + (t.text.empty() ? " at the end" : ", not '" +
                                                                                    t.text + "'"));
    }
    return core::Status::Ok();
  }

  // The comment lines right above `line`.
  std::string CommentAbove(int line) const {
    std::vector<std::string> lines;
    for (int l = line - 1; lx_.comments.count(l) != 0; --l) lines.push_back(lx_.comments.at(l));
    std::reverse(lines.begin(), lines.end());
    std::string out;
    for (const std::string& l : lines) out += (out.empty() ? "" : " ") + l;
    return out;
  }

  core::Status Struct(const Token& keyword, const std::string& package, LcmStruct* s) {
    const Token name = Next();
    if (!IsIdentifier(name.text)) return Error(name, "struct name expected");
    s->full_name = package.empty() ? name.text : package + "." + name.text;
    s->comment = CommentAbove(keyword.line);
    if (auto st = Expect("{"); !st.ok()) return st;
    while (Peek().text != "}") {
      if (AtEnd()) return Error(Peek(), "'}' expected at the end");
      if (Peek().text == "const") {
        if (auto st = Constant(); !st.ok()) return st;
        continue;
      }
      LcmMember m;
      const Token type = Next();
      if (!IsIdentifier(type.text)) return Error(type, "member type expected");
      m.type = type.text;
      const Token member = Next();
      if (!IsIdentifier(member.text) || member.text.find('.') != std::string::npos)
        return Error(member, "member name expected after '" + type.text + "'");
      m.name = member.text;
      while (Peek().text == "[") {
        Next();
        const Token size = Next();
        LcmDimension d;
        d.text = size.text;
        if (!size.text.empty() && std::all_of(size.text.begin(), size.text.end(), [](char c) {
              return std::isdigit(static_cast<unsigned char>(c)) != 0;
            })) {
          d.size = std::stoll(size.text);
        } else if (IsIdentifier(size.text)) {
          d.variable = true;
          d.size_member = size.text;
        } else {
          return Error(size, "array size expected");
        }
        if (auto st = Expect("]"); !st.ok()) return st;
        m.dimensions.push_back(std::move(d));
      }
      const Token semi = Next();
      if (semi.text != ";") return Error(semi, "';' expected after member " + m.name);
      if (lx_.comments.count(semi.line) != 0) m.comment = lx_.comments.at(semi.line);
      for (const LcmMember& other : s->members) {
        if (other.name == m.name) return Error(member, "member " + m.name + " declared twice");
      }
      s->members.push_back(std::move(m));
    }
    Next();  // '}'
    return core::Status::Ok();
  }

  // `const type NAME = value[, NAME = value];`: part of the API, not of the encoding.
  core::Status Constant() {
    Next();  // const
    const Token type = Next();
    if (Primitives().count(type.text) == 0) return Error(type, "constant type expected");
    while (true) {
      const Token name = Next();
      if (!IsIdentifier(name.text)) return Error(name, "constant name expected");
      if (auto st = Expect("="); !st.ok()) return st;
      const Token value = Next();
      if (value.text.empty()) return Error(value, "constant value expected");
      const Token sep = Next();
      if (sep.text == ";") return core::Status::Ok();
      if (sep.text != ",") return Error(sep, "';' expected after constant " + name.text);
    }
  }

  std::string file_;
  Lexed lx_;
  std::size_t pos_ = 0;
};

// lcm-gen's hash steps (lcmgen.c: signed 64-bit, its >> arithmetic, wrapping), done in unsigned
// arithmetic where C++ would call the wrap overflow.
std::int64_t HashUpdate(std::int64_t v, char c) {
  const auto u = static_cast<std::uint64_t>(v);
  return static_cast<std::int64_t>(((u << 8) ^ static_cast<std::uint64_t>(v >> 55)) +
                                   static_cast<std::uint64_t>(static_cast<std::int64_t>(c)));
}

std::int64_t HashString(std::int64_t v, const std::string& s) {
  v = HashUpdate(v, static_cast<char>(s.size()));
  for (char c : s) v = HashUpdate(v, c);
  return v;
}

// The struct's own part of the fingerprint: member names, primitive types and dimensions.
std::uint64_t BaseHash(const LcmStruct& s) {
  std::int64_t v = 0x12345678;
  for (const LcmMember& m : s.members) {
    v = HashString(v, m.name);
    if (m.primitive) v = HashString(v, m.type);
    v = HashUpdate(v, static_cast<char>(m.dimensions.size()));
    for (const LcmDimension& d : m.dimensions) {
      v = HashUpdate(v, d.variable ? 1 : 0);
      v = HashString(v, d.text);
    }
  }
  return static_cast<std::uint64_t>(v);
}

// Big-endian reads within the buffer.
class Reader {
 public:
  explicit Reader(std::span<const std::uint8_t> b) : b_(b) {}
  bool Take(std::size_t n, const std::uint8_t** p) {
    if (b_.size() - pos_ < n) return false;
    *p = b_.data() + pos_;
    pos_ += n;
    return true;
  }
  bool U(std::size_t n, std::uint64_t* v) {
    const std::uint8_t* p = nullptr;
    if (!Take(n, &p)) return false;
    *v = 0;
    for (std::size_t i = 0; i < n; ++i) *v = (*v << 8) | p[i];
    return true;
  }
  std::size_t left() const { return b_.size() - pos_; }

 private:
  std::span<const std::uint8_t> b_;
  std::size_t pos_ = 0;
};

// A one-dimensional byte array: JSON carries it as a base64 string.
bool IsBytes(const LcmMember& m) { return m.type == "byte" && m.dimensions.size() == 1; }


core::Status Truncated(const std::string& where) {
  return core::InvalidArgumentError("message truncated at " + where);
}

}  // namespace

std::string Base64(std::span<const std::uint8_t> b) {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((b.size() + 2) / 3 * 4);
  for (std::size_t i = 0; i < b.size(); i += 3) {
    const std::size_t n = std::min<std::size_t>(3, b.size() - i);
    std::uint32_t v = static_cast<std::uint32_t>(b[i]) << 16;
    if (n > 1) v |= static_cast<std::uint32_t>(b[i + 1]) << 8;
    if (n > 2) v |= b[i + 2];
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += n > 1 ? kAlphabet[(v >> 6) & 63] : '=';
    out += n > 2 ? kAlphabet[v & 63] : '=';
  }
  return out;
}

core::StatusOr<LcmTypes> LcmTypes::Parse(
    const std::vector<std::pair<std::string, std::string>>& files) {
  std::vector<Parsed> parsed;
  for (const auto& [name, text] : files) {
    auto lexed = Lex(name, text);
    if (!lexed.ok()) return lexed.status();
    Parser p(name, std::move(lexed).value());
    if (auto s = p.Run(&parsed); !s.ok()) return s;
  }
  LcmTypes out;
  std::set<std::string> names;
  for (const Parsed& p : parsed) {
    if (!names.insert(p.s.full_name).second) {
      return core::InvalidArgumentError(p.file + ":" + std::to_string(p.line) + ": struct " +
                                        p.s.full_name + " defined twice");
    }
  }
  for (Parsed& p : parsed) {
    std::set<std::string> before;  // members declared so far (sizes must come first)
    for (LcmMember& m : p.s.members) {
      m.primitive = Primitives().count(m.type) != 0;
      if (!m.primitive) {
        const std::string qualified =
            m.type.find('.') != std::string::npos || p.package.empty() ? m.type
                                                                       : p.package + "." + m.type;
        if (names.count(qualified) == 0) {
          return core::InvalidArgumentError(p.file + ": " + p.s.full_name + "." + m.name +
                                            ": unknown type " + m.type);
        }
        m.type = qualified;
      }
      for (const LcmDimension& d : m.dimensions) {
        if (!d.variable) continue;
        const auto size = std::find_if(p.s.members.begin(), p.s.members.end(),
                                       [&](const LcmMember& x) { return x.name == d.size_member; });
        const bool integer = size != p.s.members.end() && size->dimensions.empty() &&
                             (size->type == "int8_t" || size->type == "int16_t" ||
                              size->type == "int32_t" || size->type == "int64_t");
        if (!integer || before.count(d.size_member) == 0) {
          return core::InvalidArgumentError(p.file + ": " + p.s.full_name + "." + m.name +
                                            ": array size " + d.size_member +
                                            " is not an integer member declared before it");
        }
      }
      before.insert(m.name);
    }
    out.structs_[p.s.full_name] = std::move(p.s);
  }
  // Fingerprints: the struct's own hash plus each struct member's, rotated left by one; a type
  // met again on the way down (recursion) adds nothing.
  std::function<std::uint64_t(const std::string&, std::vector<std::string>&)> hash =
      [&](const std::string& name, std::vector<std::string>& parents) -> std::uint64_t {
    if (std::find(parents.begin(), parents.end(), name) != parents.end()) return 0;
    const LcmStruct& s = out.structs_.at(name);
    parents.push_back(name);
    std::uint64_t h = BaseHash(s);
    for (const LcmMember& m : s.members) {
      if (!m.primitive) h += hash(m.type, parents);
    }
    parents.pop_back();
    return (h << 1) + ((h >> 63) & 1);
  };
  for (auto& [name, s] : out.structs_) {
    std::vector<std::string> parents;
    s.fingerprint = hash(name, parents);
    out.by_fingerprint_[s.fingerprint] = name;
  }
  return out;
}

const LcmTypes& LcmTypes::Project() {
  static const LcmTypes types = [] {
    auto parsed = Parse(msgs::LcmDefinitions());
    if (!parsed.ok()) {
      std::fprintf(stderr, "fatal: the embedded LCM definitions: %s\n",
                   parsed.status().ToString().c_str());
      std::abort();
    }
    return std::move(parsed).value();
  }();
  return types;
}

const LcmStruct* LcmTypes::Find(const std::string& full_name) const {
  const auto it = structs_.find(full_name);
  return it == structs_.end() ? nullptr : &it->second;
}

const LcmStruct* LcmTypes::FindByFingerprint(std::uint64_t fingerprint) const {
  const auto it = by_fingerprint_.find(fingerprint);
  return it == by_fingerprint_.end() ? nullptr : Find(it->second);
}

std::vector<std::string> LcmTypes::Names() const {
  std::vector<std::string> out;
  for (const auto& [name, s] : structs_) out.push_back(name);
  return out;
}

namespace {

core::StatusOr<Json::Value> DecodePrimitive(const std::string& type, Reader& r,
                                            const std::string& where) {
  std::uint64_t u = 0;
  if (type == "int8_t" || type == "byte" || type == "boolean") {
    if (!r.U(1, &u)) return Truncated(where);
    if (type == "byte") return Json::Value(static_cast<Json::UInt>(u));
    if (type == "boolean") return Json::Value(u != 0);
    return Json::Value(static_cast<Json::Int>(static_cast<std::int8_t>(u)));
  }
  if (type == "int16_t") {
    if (!r.U(2, &u)) return Truncated(where);
    return Json::Value(static_cast<Json::Int>(static_cast<std::int16_t>(u)));
  }
  if (type == "int32_t") {
    if (!r.U(4, &u)) return Truncated(where);
    return Json::Value(static_cast<Json::Int>(static_cast<std::int32_t>(u)));
  }
  if (type == "int64_t") {
    if (!r.U(8, &u)) return Truncated(where);
    return Json::Value(static_cast<Json::Int64>(u));
  }
  if (type == "float") {
    if (!r.U(4, &u)) return Truncated(where);
    return Json::Value(static_cast<double>(std::bit_cast<float>(static_cast<std::uint32_t>(u))));
  }
  if (type == "double") {
    if (!r.U(8, &u)) return Truncated(where);
    return Json::Value(std::bit_cast<double>(u));
  }
  // string: int32 length including the NUL, the bytes, the NUL.
  if (!r.U(4, &u)) return Truncated(where);
  const auto n = static_cast<std::int32_t>(u);
  const std::uint8_t* p = nullptr;
  if (n < 1 || !r.Take(static_cast<std::size_t>(n), &p) || p[n - 1] != 0) {
    return core::InvalidArgumentError("bad string at " + where);
  }
  return Json::Value(std::string(reinterpret_cast<const char*>(p), static_cast<std::size_t>(n - 1)));
}

}  // namespace

core::StatusOr<Json::Value> LcmTypes::Decode(std::span<const std::uint8_t> bytes,
                                             const LcmStruct** type) const {
  Reader r(bytes);
  std::uint64_t fingerprint = 0;
  if (!r.U(8, &fingerprint)) return core::InvalidArgumentError("message shorter than 8 bytes");
  const LcmStruct* s = FindByFingerprint(fingerprint);
  if (s == nullptr) {
    char hex[40];
    std::snprintf(hex, sizeof(hex), "0x%016llx", static_cast<unsigned long long>(fingerprint));
    return core::InvalidArgumentError(std::string("unknown fingerprint ") + hex);
  }
  if (type != nullptr) *type = s;

  std::function<core::StatusOr<Json::Value>(const LcmStruct&, const std::string&)> decode_struct;
  // One value of the member, or its array from dimension `dim` on.
  std::function<core::StatusOr<Json::Value>(const LcmMember&, const Json::Value&, std::size_t,
                                            const std::string&)>
      decode_member = [&](const LcmMember& m, const Json::Value& obj, std::size_t dim,
                          const std::string& where) -> core::StatusOr<Json::Value> {
    if (dim == m.dimensions.size()) {
      return m.primitive ? DecodePrimitive(m.type, r, where) : decode_struct(*Find(m.type), where);
    }
    const LcmDimension& d = m.dimensions[dim];
    const std::int64_t n = d.variable ? obj[d.size_member].asInt64() : d.size;
    if (n < 0) return core::InvalidArgumentError("negative array size at " + where);
    // Each element takes at least one byte: a size beyond what is left is a corrupt message.
    if (static_cast<std::uint64_t>(n) > r.left()) return Truncated(where);
    if (IsBytes(m)) {  // base64, as Foxglove's JSON schemas carry bytes
      const std::uint8_t* p = nullptr;
      r.Take(static_cast<std::size_t>(n), &p);
      return Json::Value(Base64({p, static_cast<std::size_t>(n)}));
    }
    Json::Value arr(Json::arrayValue);
    for (std::int64_t i = 0; i < n; ++i) {
      auto v = decode_member(m, obj, dim + 1, where);
      if (!v.ok()) return v.status();
      arr.append(std::move(v).value());
    }
    return arr;
  };
  decode_struct = [&](const LcmStruct& st,
                      const std::string& where) -> core::StatusOr<Json::Value> {
    Json::Value obj(Json::objectValue);
    for (const LcmMember& m : st.members) {
      auto v = decode_member(m, obj, 0, where + "." + m.name);
      if (!v.ok()) return v.status();
      obj[m.name] = std::move(v).value();
    }
    return obj;
  };
  auto out = decode_struct(*s, s->full_name);
  if (!out.ok()) return out.status();
  if (r.left() != 0) {
    return core::InvalidArgumentError(std::to_string(r.left()) + " bytes after the end of " +
                                      s->full_name);
  }
  return out;
}

Json::Value LcmTypes::JsonSchema(const LcmStruct& type) const {
  std::function<Json::Value(const LcmStruct&)> object = [&](const LcmStruct& s) {
    Json::Value o(Json::objectValue);
    o["type"] = "object";
    o["title"] = s.full_name;
    if (!s.comment.empty()) o["description"] = s.comment;
    Json::Value props(Json::objectValue);
    Json::Value required(Json::arrayValue);
    for (const LcmMember& m : s.members) {
      Json::Value v(Json::objectValue);
      if (!m.primitive) {
        v = object(*Find(m.type));
      } else if (m.type == "float" || m.type == "double") {
        v["type"] = "number";
      } else if (m.type == "string") {
        v["type"] = "string";
      } else if (m.type == "boolean") {
        v["type"] = "boolean";
      } else {
        v["type"] = "integer";
      }
      if (IsBytes(m)) {
        v = Json::Value(Json::objectValue);
        v["type"] = "string";
        v["contentEncoding"] = "base64";
      }
      for (std::size_t k = IsBytes(m) ? 0 : m.dimensions.size(); k-- > 0;) {
        Json::Value arr(Json::objectValue);
        arr["type"] = "array";
        arr["items"] = v;
        if (!m.dimensions[k].variable) {
          arr["minItems"] = static_cast<Json::Int64>(m.dimensions[k].size);
          arr["maxItems"] = static_cast<Json::Int64>(m.dimensions[k].size);
        }
        v = arr;
      }
      if (!m.comment.empty()) v["description"] = m.comment;
      props[m.name] = v;
      required.append(m.name);
    }
    o["properties"] = props;
    o["required"] = required;
    return o;
  };
  Json::Value schema = object(type);
  schema["$schema"] = "https://json-schema.org/draft/2020-12/schema";
  return schema;
}

}  // namespace autopilot::telemetry
