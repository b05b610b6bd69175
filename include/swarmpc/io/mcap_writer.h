// A small writer of MCAP log files (https://mcap.dev/spec, format version 0): uncompressed
// chunks with message indexes, and a summary section (schemas, channels, statistics, chunk
// indexes, summary offsets), so indexed readers (Foxglove, PlotJuggler, @mcap/core) seek in it.
#pragma once

#include <cstdint>
#include <map>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

namespace swarmpc {

/// CRC-32 (ISO-HDLC / zlib: reflected polynomial 0xEDB88320, initial and final XOR 0xFFFFFFFF)
/// of `data`, continuing from `crc` (the CRC of the bytes before; 0 to start).
std::uint32_t Crc32(std::string_view data, std::uint32_t crc = 0);

/// Writes one MCAP file to a stream. Usage: AddSchema, AddChannel, WriteMessage..., Finish.
/// Messages go into chunks of about `chunk_size` bytes; each chunk is followed by one message
/// index per channel. Log times need not be ordered (chunk indexes record their range).
/// Not thread-safe. The stream must stay alive until `Finish`.
class McapWriter {
 public:
  struct Options {
    std::string profile;                ///< header profile ("" = none)
    std::string library = "swarmpc";    ///< header library
    std::size_t chunk_size = 1u << 20;  ///< uncompressed bytes per chunk before it is closed
  };

  /// Writes the magic and the header record.
  McapWriter(std::ostream* out, Options options);
  explicit McapWriter(std::ostream* out) : McapWriter(out, Options{}) {}
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  /// Registers a schema (e.g. name "foxglove.PoseInFrame", encoding "jsonschema", data the JSON
  /// schema text) and returns its id (1, 2, …). Written to the data section at once.
  std::uint16_t AddSchema(std::string_view name, std::string_view encoding, std::string_view data);
  /// Registers a channel on `schema_id` (0 = schemaless) and returns its id (0, 1, …).
  std::uint16_t AddChannel(std::uint16_t schema_id, std::string_view topic,
                           std::string_view message_encoding,
                           const std::map<std::string, std::string>& metadata = {});
  /// Appends a message; its sequence number counts per channel from 0. Times in nanoseconds.
  void WriteMessage(std::uint16_t channel_id, std::uint64_t log_time_ns,
                    std::uint64_t publish_time_ns, std::string_view data);
  /// Closes the last chunk, writes data end, the summary section, footer and magic.
  /// Returns false when the stream failed at any point.
  bool Finish();

  std::uint64_t message_count() const { return message_count_; }

 private:
  struct Schema {
    std::uint16_t id;
    std::string name, encoding, data;
  };
  struct Channel {
    std::uint16_t id, schema_id;
    std::string topic, encoding;
    std::map<std::string, std::string> metadata;
    std::uint32_t next_sequence = 0;
  };
  struct ChunkIndex {
    std::uint64_t start_time, end_time, offset, length;
    std::map<std::uint16_t, std::uint64_t> message_index_offsets;
    std::uint64_t message_index_length, size;
  };

  void Emit(std::string_view bytes, bool data_section = true);
  void FlushChunk();

  std::ostream* out_;
  Options options_;
  std::uint64_t position_ = 0;
  std::uint32_t data_crc_ = 0;
  std::vector<Schema> schemas_;
  std::vector<Channel> channels_;
  std::vector<ChunkIndex> chunk_indexes_;
  std::map<std::uint16_t, std::uint64_t> channel_message_counts_;
  std::uint64_t message_count_ = 0, start_time_ = 0, end_time_ = 0;
  // The open chunk: its records, their time range, and (log time, offset) per channel.
  std::string chunk_;
  std::uint64_t chunk_start_ = 0, chunk_end_ = 0;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_index_;
  bool finished_ = false;
};

}  // namespace swarmpc
