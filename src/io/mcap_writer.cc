#include "swarmpc/io/mcap_writer.h"

#include <algorithm>
#include <array>
#include <limits>

namespace swarmpc {
namespace {

// Record opcodes (MCAP spec, "Records").
enum Opcode : std::uint8_t {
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

constexpr std::string_view kMagic("\x89MCAP0\r\n", 8);

std::array<std::uint32_t, 256> MakeCrcTable() {
  std::array<std::uint32_t, 256> table{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    table[i] = c;
  }
  return table;
}

// Little-endian serialisation into a byte string.
void PutU8(std::string* s, std::uint8_t v) { s->push_back(static_cast<char>(v)); }
template <typename T>
void PutLe(std::string* s, T v) {
  for (size_t i = 0; i < sizeof(T); ++i) s->push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}
void PutU16(std::string* s, std::uint16_t v) { PutLe(s, v); }
void PutU32(std::string* s, std::uint32_t v) { PutLe(s, v); }
void PutU64(std::string* s, std::uint64_t v) { PutLe(s, v); }
void PutString(std::string* s, std::string_view v) {
  PutU32(s, static_cast<std::uint32_t>(v.size()));
  s->append(v);
}
// A record: opcode, u64 content length, content.
std::string Record(std::uint8_t opcode, const std::string& content) {
  std::string r;
  r.reserve(9 + content.size());
  PutU8(&r, opcode);
  PutU64(&r, content.size());
  r.append(content);
  return r;
}

}  // namespace

std::uint32_t Crc32(std::string_view data, std::uint32_t crc) {
  static const std::array<std::uint32_t, 256> kTable = MakeCrcTable();
  crc = ~crc;
  for (unsigned char byte : data) crc = kTable[(crc ^ byte) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

McapWriter::McapWriter(std::ostream* out, Options options)
    : out_(out), options_(std::move(options)) {
  Emit(kMagic);
  std::string header;
  PutString(&header, options_.profile);
  PutString(&header, options_.library);
  Emit(Record(kHeader, header));
}

void McapWriter::Emit(std::string_view bytes, bool data_section) {
  out_->write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  position_ += bytes.size();
  if (data_section) data_crc_ = Crc32(bytes, data_crc_);
}

namespace {
std::string SchemaContent(std::uint16_t id, std::string_view name, std::string_view encoding,
                          std::string_view data) {
  std::string c;
  PutU16(&c, id);
  PutString(&c, name);
  PutString(&c, encoding);
  PutString(&c, data);  // u32 length + bytes, as a string
  return c;
}
std::string ChannelContent(std::uint16_t id, std::uint16_t schema_id, std::string_view topic,
                           std::string_view encoding,
                           const std::map<std::string, std::string>& metadata) {
  std::string c;
  PutU16(&c, id);
  PutU16(&c, schema_id);
  PutString(&c, topic);
  PutString(&c, encoding);
  std::string map;
  for (const auto& [key, value] : metadata) {
    PutString(&map, key);
    PutString(&map, value);
  }
  PutU32(&c, static_cast<std::uint32_t>(map.size()));
  c += map;
  return c;
}
}  // namespace

std::uint16_t McapWriter::AddSchema(std::string_view name, std::string_view encoding,
                                    std::string_view data) {
  const auto id = static_cast<std::uint16_t>(schemas_.size() + 1);
  schemas_.push_back({id, std::string(name), std::string(encoding), std::string(data)});
  Emit(Record(kSchema, SchemaContent(id, name, encoding, data)));
  return id;
}

std::uint16_t McapWriter::AddChannel(std::uint16_t schema_id, std::string_view topic,
                                     std::string_view message_encoding,
                                     const std::map<std::string, std::string>& metadata) {
  const auto id = static_cast<std::uint16_t>(channels_.size());
  channels_.push_back(
      {id, schema_id, std::string(topic), std::string(message_encoding), metadata, 0});
  channel_message_counts_[id] = 0;
  Emit(Record(kChannel, ChannelContent(id, schema_id, topic, message_encoding, metadata)));
  return id;
}

void McapWriter::WriteMessage(std::uint16_t channel_id, std::uint64_t log_time_ns,
                              std::uint64_t publish_time_ns, std::string_view data) {
  Channel& channel = channels_.at(channel_id);
  std::string content;
  content.reserve(22 + data.size());
  PutU16(&content, channel_id);
  PutU32(&content, channel.next_sequence++);
  PutU64(&content, log_time_ns);
  PutU64(&content, publish_time_ns);
  content.append(data);
  if (chunk_.empty()) {
    chunk_start_ = log_time_ns;
    chunk_end_ = log_time_ns;
  }
  chunk_start_ = std::min(chunk_start_, log_time_ns);
  chunk_end_ = std::max(chunk_end_, log_time_ns);
  chunk_index_[channel_id].emplace_back(log_time_ns, chunk_.size());
  chunk_ += Record(kMessage, content);
  if (message_count_ == 0) start_time_ = end_time_ = log_time_ns;
  start_time_ = std::min(start_time_, log_time_ns);
  end_time_ = std::max(end_time_, log_time_ns);
  ++message_count_;
  ++channel_message_counts_[channel_id];
  if (chunk_.size() >= options_.chunk_size) FlushChunk();
}

void McapWriter::FlushChunk() {
  if (chunk_.empty()) return;
  ChunkIndex index{};
  index.start_time = chunk_start_;
  index.end_time = chunk_end_;
  index.offset = position_;
  index.size = chunk_.size();
  std::string content;
  content.reserve(chunk_.size() + 40);
  PutU64(&content, chunk_start_);
  PutU64(&content, chunk_end_);
  PutU64(&content, chunk_.size());  // uncompressed size
  PutU32(&content, Crc32(chunk_));  // uncompressed CRC
  PutString(&content, "");          // no compression
  PutU64(&content, chunk_.size());
  content += chunk_;
  const std::string record = Record(kChunk, content);
  index.length = record.size();
  Emit(record);
  const std::uint64_t indexes_start = position_;
  for (const auto& [channel_id, entries] : chunk_index_) {
    std::string c;
    PutU16(&c, channel_id);
    PutU32(&c, static_cast<std::uint32_t>(entries.size() * 16));
    for (const auto& [time, offset] : entries) {
      PutU64(&c, time);
      PutU64(&c, offset);
    }
    index.message_index_offsets[channel_id] = position_;
    Emit(Record(kMessageIndex, c));
  }
  index.message_index_length = position_ - indexes_start;
  chunk_indexes_.push_back(index);
  chunk_.clear();
  chunk_index_.clear();
}

bool McapWriter::Finish() {
  if (finished_) return static_cast<bool>(*out_);
  finished_ = true;
  FlushChunk();
  std::string data_end;
  PutU32(&data_end, data_crc_);
  Emit(Record(kDataEnd, data_end), false);

  // Summary section: groups of records, each listed in a summary offset.
  const std::uint64_t summary_start = position_;
  std::uint32_t summary_crc = 0;
  struct Group {
    std::uint8_t opcode;
    std::uint64_t start, length;
  };
  std::vector<Group> groups;
  auto emit_summary = [&](const std::string& bytes) {
    Emit(bytes, false);
    summary_crc = Crc32(bytes, summary_crc);
  };
  auto group = [&](std::uint8_t opcode, const std::vector<std::string>& records) {
    if (records.empty()) return;
    Group g{opcode, position_, 0};
    for (const std::string& r : records) {
      emit_summary(r);
      g.length += r.size();
    }
    groups.push_back(g);
  };
  std::vector<std::string> records;
  for (const Schema& s : schemas_) {
    records.push_back(Record(kSchema, SchemaContent(s.id, s.name, s.encoding, s.data)));
  }
  group(kSchema, records);
  records.clear();
  for (const Channel& c : channels_) {
    records.push_back(
        Record(kChannel, ChannelContent(c.id, c.schema_id, c.topic, c.encoding, c.metadata)));
  }
  group(kChannel, records);
  records.clear();
  {
    std::string c;
    PutU64(&c, message_count_);
    PutU16(&c, static_cast<std::uint16_t>(schemas_.size()));
    PutU32(&c, static_cast<std::uint32_t>(channels_.size()));
    PutU32(&c, 0);  // attachments
    PutU32(&c, 0);  // metadata
    PutU32(&c, static_cast<std::uint32_t>(chunk_indexes_.size()));
    PutU64(&c, start_time_);
    PutU64(&c, end_time_);
    PutU32(&c, static_cast<std::uint32_t>(channel_message_counts_.size() * 10));
    for (const auto& [id, count] : channel_message_counts_) {
      PutU16(&c, id);
      PutU64(&c, count);
    }
    records.push_back(Record(kStatistics, c));
  }
  group(kStatistics, records);
  records.clear();
  for (const ChunkIndex& i : chunk_indexes_) {
    std::string c;
    PutU64(&c, i.start_time);
    PutU64(&c, i.end_time);
    PutU64(&c, i.offset);
    PutU64(&c, i.length);
    PutU32(&c, static_cast<std::uint32_t>(i.message_index_offsets.size() * 10));
    for (const auto& [id, offset] : i.message_index_offsets) {
      PutU16(&c, id);
      PutU64(&c, offset);
    }
    PutU64(&c, i.message_index_length);
    PutString(&c, "");
    PutU64(&c, i.size);  // compressed size = uncompressed size
    PutU64(&c, i.size);
    records.push_back(Record(kChunkIndex, c));
  }
  group(kChunkIndex, records);

  const std::uint64_t summary_offset_start = position_;
  for (const Group& g : groups) {
    std::string c;
    PutU8(&c, g.opcode);
    PutU64(&c, g.start);
    PutU64(&c, g.length);
    emit_summary(Record(kSummaryOffset, c));
  }
  // Footer: its CRC covers the summary section up to and including summary_offset_start.
  std::string footer;
  PutU8(&footer, kFooter);
  PutU64(&footer, 20);
  PutU64(&footer, summary_start);
  PutU64(&footer, summary_offset_start);
  summary_crc = Crc32(footer, summary_crc);
  PutU32(&footer, summary_crc);
  Emit(footer, false);
  Emit(kMagic, false);
  out_->flush();
  return static_cast<bool>(*out_);
}

}  // namespace swarmpc
