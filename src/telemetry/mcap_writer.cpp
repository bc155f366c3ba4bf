#include "autopilot/telemetry/mcap_writer.hpp"

#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <limits>

namespace autopilot::telemetry {
namespace {

constexpr std::uint8_t kMagic[] = {0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'};

enum Op : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kStatistics = 0x0B,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

// Little-endian serialisation of the spec's field types into a byte buffer.
class Bytes {
 public:
  template <class T>
  void Int(T v) {
    for (std::size_t i = 0; i < sizeof(T); ++i)
      b_.push_back(static_cast<std::uint8_t>(static_cast<std::uint64_t>(v) >> (8 * i)));
  }
  void Raw(std::span<const std::uint8_t> d) { b_.insert(b_.end(), d.begin(), d.end()); }
  void Str(const std::string& s) {
    Int(static_cast<std::uint32_t>(s.size()));
    Raw({reinterpret_cast<const std::uint8_t*>(s.data()), s.size()});
  }
  void StrMap(const std::map<std::string, std::string>& m) {
    Bytes body;
    for (const auto& [k, v] : m) {
      body.Str(k);
      body.Str(v);
    }
    Int(static_cast<std::uint32_t>(body.size()));
    Raw(body.data());
  }
  // <opcode><uint64 length><content>
  void Record(std::uint8_t op, const Bytes& content) {
    Int(op);
    Int(static_cast<std::uint64_t>(content.size()));
    Raw(content.data());
  }
  std::span<const std::uint8_t> data() const { return b_; }
  std::size_t size() const { return b_.size(); }
  void clear() { b_.clear(); }

 private:
  std::vector<std::uint8_t> b_;
};

std::uint32_t Crc(std::uint32_t crc, std::span<const std::uint8_t> d) {
  // zlib's crc32 takes uInt lengths: feed large buffers in pieces.
  while (!d.empty()) {
    const std::size_t n = std::min<std::size_t>(d.size(), std::numeric_limits<uInt>::max());
    crc = static_cast<std::uint32_t>(crc32(crc, d.data(), static_cast<uInt>(n)));
    d = d.subspan(n);
  }
  return crc;
}

struct ChunkIndex {
  std::uint64_t start_time = 0;
  std::uint64_t end_time = 0;
  std::uint64_t offset = 0;
  std::uint64_t length = 0;
  std::map<std::uint16_t, std::uint64_t> message_index_offsets;
  std::uint64_t message_index_length = 0;
  std::uint64_t compressed_size = 0;
  std::uint64_t uncompressed_size = 0;
};

}  // namespace

struct McapWriter::State {
  Options options;
  std::ofstream out;
  std::string path;
  std::uint64_t offset = 0;    // bytes written to the file
  std::uint32_t data_crc = 0;  // of every byte written before the summary
  bool closed = false;
  core::Status error;

  std::vector<Bytes> schemas;   // Schema record contents, by id - 1
  std::vector<Bytes> channels;  // Channel record contents, by id - 1
  std::vector<bool> channel_written;
  std::vector<bool> schema_written;
  std::vector<std::uint16_t> channel_schema;

  // The open chunk.
  Bytes chunk;
  std::uint64_t chunk_start = 0;
  std::uint64_t chunk_end = 0;
  bool chunk_has_messages = false;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_index;

  std::vector<ChunkIndex> chunk_indexes;
  std::map<std::uint16_t, std::uint64_t> channel_counts;
  std::uint64_t messages = 0;
  std::uint64_t first_time = 0;
  std::uint64_t last_time = 0;

  void Emit(std::span<const std::uint8_t> d, bool in_data_section = true) {
    if (!error.ok()) return;
    out.write(reinterpret_cast<const char*>(d.data()), static_cast<std::streamsize>(d.size()));
    if (!out) error = core::InternalError("cannot write " + path);
    offset += d.size();
    if (in_data_section) data_crc = Crc(data_crc, d);
  }

  void FlushChunk() {
    if (chunk.size() == 0) return;
    std::vector<std::uint8_t> compressed;
    std::span<const std::uint8_t> records = chunk.data();
    if (options.compression == "zstd") {
      compressed.resize(ZSTD_compressBound(chunk.size()));
      const std::size_t n =
          ZSTD_compress(compressed.data(), compressed.size(), chunk.data().data(), chunk.size(), 3);
      if (ZSTD_isError(n) != 0U) {
        error = core::InternalError(std::string("zstd: ") + ZSTD_getErrorName(n));
        return;
      }
      compressed.resize(n);
      records = compressed;
    }
    Bytes c;
    c.Int(chunk_has_messages ? chunk_start : std::uint64_t{0});
    c.Int(chunk_has_messages ? chunk_end : std::uint64_t{0});
    c.Int(static_cast<std::uint64_t>(chunk.size()));
    c.Int(Crc(0, chunk.data()));
    c.Str(options.compression);
    c.Int(static_cast<std::uint64_t>(records.size()));
    c.Raw(records);
    Bytes record;
    record.Record(kChunk, c);

    ChunkIndex ci;
    ci.start_time = chunk_has_messages ? chunk_start : 0;
    ci.end_time = chunk_has_messages ? chunk_end : 0;
    ci.offset = offset;
    ci.length = record.size();
    ci.compressed_size = records.size();
    ci.uncompressed_size = chunk.size();
    Emit(record.data());

    const std::uint64_t index_start = offset;
    for (const auto& [channel, entries] : chunk_index) {
      Bytes mi;
      mi.Int(channel);
      mi.Int(static_cast<std::uint32_t>(entries.size() * 16));
      for (const auto& [t, off] : entries) {
        mi.Int(t);
        mi.Int(off);
      }
      Bytes r;
      r.Record(kMessageIndex, mi);
      ci.message_index_offsets[channel] = offset;
      Emit(r.data());
    }
    ci.message_index_length = offset - index_start;
    chunk_indexes.push_back(std::move(ci));
    chunk.clear();
    chunk_index.clear();
    chunk_has_messages = false;
  }
};

McapWriter::McapWriter(std::unique_ptr<State> state) : s_(std::move(state)) {}
McapWriter::McapWriter(McapWriter&&) noexcept = default;
McapWriter& McapWriter::operator=(McapWriter&&) noexcept = default;
McapWriter::~McapWriter() {
  if (s_) (void)Close();
}

core::StatusOr<McapWriter> McapWriter::Open(const std::string& path, const Options& options) {
  if (options.compression != "" && options.compression != "zstd") {
    return core::InvalidArgumentError("MCAP compression must be zstd or none, not '" +
                                      options.compression + "'");
  }
  auto s = std::make_unique<State>();
  s->options = options;
  s->path = path;
  s->out.open(path, std::ios::binary | std::ios::trunc);
  if (!s->out) return core::NotFoundError("cannot create " + path);
  s->Emit(kMagic);
  Bytes h;
  h.Str(options.profile);
  h.Str(options.library);
  Bytes r;
  r.Record(kHeader, h);
  s->Emit(r.data());
  if (!s->error.ok()) return s->error;
  return McapWriter(std::move(s));
}

std::uint16_t McapWriter::AddSchema(const std::string& name, const std::string& encoding,
                                    const std::string& data) {
  Bytes b;
  b.Int(static_cast<std::uint16_t>(s_->schemas.size() + 1));
  b.Str(name);
  b.Str(encoding);
  b.Str(data);  // uint32 length-prefixed bytes
  s_->schemas.push_back(std::move(b));
  s_->schema_written.push_back(false);
  return static_cast<std::uint16_t>(s_->schemas.size());
}

std::uint16_t McapWriter::AddChannel(std::uint16_t schema_id, const std::string& topic,
                                     const std::string& message_encoding,
                                     const std::map<std::string, std::string>& metadata) {
  Bytes b;
  b.Int(static_cast<std::uint16_t>(s_->channels.size()));  // ids from 0, as the spec allows
  b.Int(schema_id);
  b.Str(topic);
  b.Str(message_encoding);
  b.StrMap(metadata);
  s_->channels.push_back(std::move(b));
  s_->channel_written.push_back(false);
  s_->channel_schema.push_back(schema_id);
  return static_cast<std::uint16_t>(s_->channels.size() - 1);
}

core::Status McapWriter::Write(std::uint16_t channel_id, std::uint32_t sequence,
                               std::uint64_t log_time_ns, std::uint64_t publish_time_ns,
                               std::span<const std::uint8_t> data) {
  State& s = *s_;
  if (s.closed) return core::FailedPreconditionError("MCAP writer closed");
  if (channel_id >= s.channels.size()) {
    return core::InvalidArgumentError("unknown MCAP channel " + std::to_string(channel_id));
  }
  // The channel's schema and the channel itself go before its first message, in the chunk.
  if (!s.channel_written[channel_id]) {
    const std::uint16_t schema = s.channel_schema[channel_id];
    if (schema != 0 && !s.schema_written[schema - 1U]) {
      s.chunk.Record(kSchema, s.schemas[schema - 1U]);
      s.schema_written[schema - 1U] = true;
    }
    s.chunk.Record(kChannel, s.channels[channel_id]);
    s.channel_written[channel_id] = true;
  }
  Bytes m;
  m.Int(channel_id);
  m.Int(sequence);
  m.Int(log_time_ns);
  m.Int(publish_time_ns);
  m.Raw(data);
  s.chunk_index[channel_id].emplace_back(log_time_ns, s.chunk.size());
  s.chunk.Record(kMessage, m);
  if (!s.chunk_has_messages) {
    s.chunk_start = s.chunk_end = log_time_ns;
    s.chunk_has_messages = true;
  }
  s.chunk_start = std::min(s.chunk_start, log_time_ns);
  s.chunk_end = std::max(s.chunk_end, log_time_ns);
  if (s.messages == 0) s.first_time = s.last_time = log_time_ns;
  s.first_time = std::min(s.first_time, log_time_ns);
  s.last_time = std::max(s.last_time, log_time_ns);
  ++s.messages;
  ++s.channel_counts[channel_id];
  if (s.chunk.size() >= s.options.chunk_size) s.FlushChunk();
  return s.error;
}

std::uint64_t McapWriter::message_count() const { return s_->messages; }

core::Status McapWriter::Close() {
  if (!s_ || s_->closed) return s_ ? s_->error : core::Status::Ok();
  State& s = *s_;
  s.closed = true;
  s.FlushChunk();
  Bytes de;
  de.Int(s.data_crc);  // of everything before the Data End record
  Bytes der;
  der.Record(kDataEnd, de);
  s.Emit(der.data(), false);

  // The summary: one group per opcode, each group's place in the summary offsets.
  const std::uint64_t summary_start = s.offset;
  std::uint32_t summary_crc = 0;
  std::vector<std::pair<std::uint8_t, std::pair<std::uint64_t, std::uint64_t>>> groups;
  auto group = [&](std::uint8_t op, const Bytes& records) {
    if (records.size() == 0) return;
    groups.push_back({op, {s.offset, records.size()}});
    summary_crc = Crc(summary_crc, records.data());
    s.Emit(records.data(), false);
  };
  Bytes schemas;
  for (const Bytes& b : s.schemas) schemas.Record(kSchema, b);
  group(kSchema, schemas);
  Bytes channels;
  for (const Bytes& b : s.channels) channels.Record(kChannel, b);
  group(kChannel, channels);
  Bytes st;
  st.Int(s.messages);
  st.Int(static_cast<std::uint16_t>(s.schemas.size()));
  st.Int(static_cast<std::uint32_t>(s.channels.size()));
  st.Int(std::uint32_t{0});  // attachments
  st.Int(std::uint32_t{0});  // metadata
  st.Int(static_cast<std::uint32_t>(s.chunk_indexes.size()));
  st.Int(s.messages == 0 ? std::uint64_t{0} : s.first_time);
  st.Int(s.messages == 0 ? std::uint64_t{0} : s.last_time);
  Bytes counts;
  for (const auto& [channel, n] : s.channel_counts) {
    counts.Int(channel);
    counts.Int(n);
  }
  st.Int(static_cast<std::uint32_t>(counts.size()));
  st.Raw(counts.data());
  Bytes stats;
  stats.Record(kStatistics, st);
  group(kStatistics, stats);
  Bytes indexes;
  for (const ChunkIndex& ci : s.chunk_indexes) {
    Bytes c;
    c.Int(ci.start_time);
    c.Int(ci.end_time);
    c.Int(ci.offset);
    c.Int(ci.length);
    Bytes offsets;
    for (const auto& [channel, off] : ci.message_index_offsets) {
      offsets.Int(channel);
      offsets.Int(off);
    }
    c.Int(static_cast<std::uint32_t>(offsets.size()));
    c.Raw(offsets.data());
    c.Int(ci.message_index_length);
    c.Str(s.options.compression);
    c.Int(ci.compressed_size);
    c.Int(ci.uncompressed_size);
    indexes.Record(kChunkIndex, c);
  }
  group(kChunkIndex, indexes);

  const std::uint64_t summary_offset_start = s.offset;
  Bytes offsets;
  for (const auto& [op, where] : groups) {
    Bytes so;
    so.Int(op);
    so.Int(where.first);
    so.Int(where.second);
    offsets.Record(kSummaryOffset, so);
  }
  summary_crc = Crc(summary_crc, offsets.data());
  s.Emit(offsets.data(), false);

  // The footer's CRC covers the summary through the footer's summary_offset_start field.
  Bytes head;
  head.Int(static_cast<std::uint8_t>(kFooter));
  head.Int(std::uint64_t{20});
  head.Int(groups.empty() ? std::uint64_t{0} : summary_start);
  head.Int(offsets.size() == 0 ? std::uint64_t{0} : summary_offset_start);
  summary_crc = Crc(summary_crc, head.data());
  head.Int(summary_crc);
  s.Emit(head.data(), false);
  s.Emit(kMagic, false);
  s.out.close();
  if (!s.out && s.error.ok()) s.error = core::InternalError("cannot close " + s.path);
  return s.error;
}

}  // namespace autopilot::telemetry
