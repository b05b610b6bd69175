#include "swarmpc/io/mcap_writer.h"

#include <gtest/gtest.h>

#include <cstring>
#include <sstream>
#include <string>
#include <vector>

namespace swarmpc {
namespace {

constexpr std::string_view kMagic("\x89MCAP0\r\n", 8);

std::uint64_t U64(const std::string& s, size_t at) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = v << 8 | static_cast<unsigned char>(s[at + i]);
  return v;
}
std::uint32_t U32(const std::string& s, size_t at) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = v << 8 | static_cast<unsigned char>(s[at + i]);
  return v;
}
std::uint16_t U16(const std::string& s, size_t at) {
  return static_cast<std::uint16_t>(static_cast<unsigned char>(s[at]) |
                                    static_cast<unsigned char>(s[at + 1]) << 8);
}

struct RawRecord {
  int opcode;
  size_t offset;  // of the opcode
  std::string content;
};

// Splits bytes[begin, end) into records (opcode, u64 length, content).
std::vector<RawRecord> Records(const std::string& bytes, size_t begin, size_t end) {
  std::vector<RawRecord> records;
  size_t at = begin;
  while (at < end) {
    const std::uint64_t length = U64(bytes, at + 1);
    records.push_back({static_cast<unsigned char>(bytes[at]), at, bytes.substr(at + 9, length)});
    at += 9 + length;
  }
  EXPECT_EQ(at, end);
  return records;
}

TEST(Crc32Test, MatchesTheStandardCheckValue) {
  EXPECT_EQ(Crc32("123456789"), 0xCBF43926u);  // CRC-32/ISO-HDLC check value
  EXPECT_EQ(Crc32(""), 0u);
  EXPECT_EQ(Crc32("6789", Crc32("12345")), 0xCBF43926u);  // continues across calls
}

TEST(McapWriterTest, EmptyFileHasMagicHeaderDataEndAndFooter) {
  std::ostringstream out;
  McapWriter writer(&out, {"", "swarmpc-test", 1024});
  ASSERT_TRUE(writer.Finish());
  const std::string b = out.str();
  ASSERT_GE(b.size(), 2 * kMagic.size() + 29);
  EXPECT_EQ(b.substr(0, 8), kMagic);
  EXPECT_EQ(b.substr(b.size() - 8), kMagic);
  // Header: opcode 0x01, length, profile "" and library "swarmpc-test".
  EXPECT_EQ(b[8], 0x01);
  EXPECT_EQ(U64(b, 9), 4u + 0u + 4u + 12u);
  EXPECT_EQ(U32(b, 17), 0u);
  EXPECT_EQ(U32(b, 21), 12u);
  EXPECT_EQ(b.substr(25, 12), "swarmpc-test");
  // Data end right after the header, CRC over magic + header.
  EXPECT_EQ(b[37], 0x0F);
  EXPECT_EQ(U64(b, 38), 4u);
  EXPECT_EQ(U32(b, 46), Crc32(std::string_view(b).substr(0, 37)));
  // Footer: the last 8 + 29 bytes.
  const size_t footer = b.size() - 8 - 29;
  EXPECT_EQ(b[footer], 0x02);
  EXPECT_EQ(U64(b, footer + 1), 20u);
}

TEST(McapWriterTest, WritesChunksIndexesAndAValidSummary) {
  std::ostringstream out;
  McapWriter::Options options;
  options.chunk_size = 100;  // small: the three messages need two chunks
  McapWriter writer(&out, options);
  const std::uint16_t schema = writer.AddSchema("test.Point", "jsonschema", R"({"type":"object"})");
  EXPECT_EQ(schema, 1);
  const std::uint16_t a = writer.AddChannel(schema, "/a", "json", {{"k", "v"}});
  const std::uint16_t b_ch = writer.AddChannel(schema, "/b", "json");
  EXPECT_EQ(a, 0);
  EXPECT_EQ(b_ch, 1);
  const std::string payload(60, 'x');
  writer.WriteMessage(a, 1000, 1000, payload);   // chunk 1 reaches 60 + 31 bytes
  writer.WriteMessage(b_ch, 500, 500, payload);  // chunk 1 closes (≥ 100 bytes)
  writer.WriteMessage(a, 3000, 2999, "{}");      // chunk 2
  EXPECT_EQ(writer.message_count(), 3u);
  ASSERT_TRUE(writer.Finish());
  const std::string f = out.str();

  const size_t footer = f.size() - 8 - 29;
  const std::uint64_t summary_start = U64(f, footer + 9);
  const std::uint64_t summary_offset_start = U64(f, footer + 17);
  const std::uint32_t summary_crc = U32(f, footer + 25);
  // Summary CRC: summary section up to and including footer.summary_offset_start.
  EXPECT_EQ(summary_crc,
            Crc32(std::string_view(f).substr(summary_start, footer + 25 - summary_start)));

  const auto data = Records(f, 8, summary_start);
  std::vector<int> opcodes;
  for (const auto& r : data) opcodes.push_back(r.opcode);
  // Header, Schema, Channel ×2, Chunk, MessageIndex ×2, Chunk, MessageIndex, DataEnd.
  EXPECT_EQ(opcodes,
            (std::vector<int>{0x01, 0x03, 0x04, 0x04, 0x06, 0x07, 0x07, 0x06, 0x07, 0x0F}));
  // Data end CRC covers everything before it.
  EXPECT_EQ(U32(data.back().content, 0), Crc32(std::string_view(f).substr(0, data.back().offset)));

  // First chunk: time range 500–1000, uncompressed, CRC over its records.
  const std::string& chunk = data[4].content;
  EXPECT_EQ(U64(chunk, 0), 500u);
  EXPECT_EQ(U64(chunk, 8), 1000u);
  const std::uint64_t size = U64(chunk, 16);
  EXPECT_EQ(U32(chunk, 28), 0u);  // compression "" (length 0)
  EXPECT_EQ(U64(chunk, 32), size);
  const std::string records = chunk.substr(40);
  ASSERT_EQ(records.size(), size);
  EXPECT_EQ(U32(chunk, 24), Crc32(records));
  const auto messages = Records(records, 0, records.size());
  ASSERT_EQ(messages.size(), 2u);
  EXPECT_EQ(messages[0].opcode, 0x05);
  EXPECT_EQ(U16(messages[0].content, 0), a);
  EXPECT_EQ(U32(messages[0].content, 2), 0u);  // sequence
  EXPECT_EQ(U64(messages[0].content, 6), 1000u);
  EXPECT_EQ(messages[0].content.substr(22), payload);
  // Message index of channel /b in chunk 1: one entry (500 ns at the second record's offset).
  const std::string& index_b = data[6].content;
  EXPECT_EQ(U16(index_b, 0), b_ch);
  EXPECT_EQ(U32(index_b, 2), 16u);
  EXPECT_EQ(U64(index_b, 6), 500u);
  EXPECT_EQ(U64(index_b, 14), messages[1].offset);

  // Summary: Schema, Channel ×2, Statistics, ChunkIndex ×2, then 4 summary offsets.
  const auto summary = Records(f, summary_start, footer);
  opcodes.clear();
  for (const auto& r : summary) opcodes.push_back(r.opcode);
  EXPECT_EQ(opcodes,
            (std::vector<int>{0x03, 0x04, 0x04, 0x0B, 0x08, 0x08, 0x0E, 0x0E, 0x0E, 0x0E}));
  EXPECT_EQ(summary[6].offset, summary_offset_start);
  const std::string& stats = summary[3].content;
  EXPECT_EQ(U64(stats, 0), 3u);   // messages
  EXPECT_EQ(U16(stats, 8), 1u);   // schemas
  EXPECT_EQ(U32(stats, 10), 2u);  // channels
  EXPECT_EQ(U32(stats, 22), 2u);  // chunks
  EXPECT_EQ(U64(stats, 26), 500u);
  EXPECT_EQ(U64(stats, 34), 3000u);
  // Chunk index 1 points at the first chunk record and its message indexes.
  const std::string& ci = summary[4].content;
  EXPECT_EQ(U64(ci, 16), data[4].offset);
  EXPECT_EQ(U64(ci, 24), 9 + data[4].content.size());
  EXPECT_EQ(U32(ci, 32), 20u);  // two (channel, offset) entries
  EXPECT_EQ(U64(ci, 38), data[5].offset);
  EXPECT_EQ(U64(ci, 48), data[6].offset);
  EXPECT_EQ(U64(ci, 56), data[7].offset - data[5].offset);  // message index length
  // Summary offsets name each group's opcode, start and length.
  EXPECT_EQ(static_cast<unsigned char>(summary[6].content[0]), 0x03);
  EXPECT_EQ(U64(summary[6].content, 1), summary[0].offset);
  EXPECT_EQ(U64(summary[6].content, 9), 9 + summary[0].content.size());
}

}  // namespace
}  // namespace swarmpc
