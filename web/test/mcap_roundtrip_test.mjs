// Reads a swarmpc run.mcap back with @mcap/core, CRCs validated (summary, every chunk, and the
// data section), and checks its channels, schemas and message counts.
// Usage: node mcap_roundtrip_test.mjs RUN.mcap --agents N
import { readFileSync } from 'node:fs';
import { McapIndexedReader, McapStreamReader } from '@mcap/core';
import { crc32 } from '@foxglove/crc';

const args = process.argv.slice(2);
const path = args[0];
const agents = Number(args[args.indexOf('--agents') + 1]);
const failures = [];
const check = (ok, what) => {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) failures.push(what);
};

const bytes = new Uint8Array(readFileSync(path));
const readable = {
  size: async () => BigInt(bytes.byteLength),
  read: async (offset, size) => bytes.subarray(Number(offset), Number(offset + size)),
};
const reader = await McapIndexedReader.Initialize({ readable }); // validates the summary CRC
check(reader.footer.summaryCrc !== 0, 'footer carries a summary CRC (validated on open)');

// Data section CRC: over every byte before the Data End record, which sits right before the
// summary section (opcode 0x0F, length 4, crc).
const dataEnd = Number(reader.footer.summaryStart) - 13;
check(bytes[dataEnd] === 0x0f, 'data end record precedes the summary section');
const stored = new DataView(bytes.buffer, bytes.byteOffset).getUint32(dataEnd + 9, true);
check(stored === crc32(bytes.subarray(0, dataEnd)), `data section CRC matches (${stored})`);

const topics = [...reader.channelsById.values()].map((c) => c.topic).sort();
const expectedTopics = ['/swarm/metrics', '/swarm/poses', '/swarm/scene', '/world/scene'];
for (const t of expectedTopics) check(topics.includes(t), `channel ${t}`);
const agentTopics = topics.filter((t) => /^\/agent\/.+\/state$/.test(t));
check(agentTopics.length === agents, `${agents} agent state channels (got ${agentTopics.length})`);
check(reader.channelsById.size === 4 + agents, `${4 + agents} channels in all`);

const schemaNames = [...reader.schemasById.values()].map((s) => s.name).sort();
const expectedSchemas = ['foxglove.PosesInFrame', 'foxglove.SceneUpdate', 'swarmpc.AgentState', 'swarmpc.TickMetrics'];
check(JSON.stringify(schemaNames) === JSON.stringify(expectedSchemas), `schemas ${schemaNames.join(', ')}`);
for (const s of reader.schemasById.values()) {
  check(s.encoding === 'jsonschema', `${s.name} is a JSON schema`);
  let parsed = null;
  try {
    parsed = JSON.parse(new TextDecoder().decode(s.data));
  } catch {}
  check(parsed !== null && parsed.type === 'object', `${s.name} schema parses`);
}
for (const c of reader.channelsById.values()) check(c.messageEncoding === 'json', `${c.topic} is json`);

// Every message through the index (chunk CRCs validated), counted per channel.
const counts = new Map();
let total = 0;
let lastTime = -1n;
let ordered = true;
for await (const m of reader.readMessages({ validateCrcs: true })) {
  const topic = reader.channelsById.get(m.channelId).topic;
  counts.set(topic, (counts.get(topic) ?? 0) + 1);
  if (m.logTime < lastTime) ordered = false;
  lastTime = m.logTime;
  if (total < 2000) JSON.parse(new TextDecoder().decode(m.data)); // messages are JSON
  ++total;
}
const stats = reader.statistics;
check(stats !== undefined && BigInt(total) === stats.messageCount, `message count ${total} = statistics ${stats?.messageCount}`);
check(ordered, 'messages come back in log-time order');
const ticks = counts.get('/swarm/poses') ?? 0;
check(ticks > 0, `${ticks} ticks of poses`);
check(counts.get('/world/scene') === 1, 'one static world scene');
for (const t of ['/swarm/scene', '/swarm/metrics', ...agentTopics]) {
  check(counts.get(t) === ticks, `${t}: ${counts.get(t)} messages`);
}
check(total === 1 + ticks * (3 + agents), `total = 1 + ticks × (3 + agents)`);

// The same file read linearly (chunk CRCs validated by the stream reader).
const stream = new McapStreamReader({ validateCrcs: true });
stream.append(bytes);
let streamed = 0;
for (let r; (r = stream.nextRecord()); ) if (r.type === 'Message') ++streamed;
check(stream.done() && streamed === total, `stream reader sees the same ${streamed} messages`);

// A pose message has one pose per agent.
for await (const m of reader.readMessages({ topics: ['/swarm/poses'], validateCrcs: true })) {
  const msg = JSON.parse(new TextDecoder().decode(m.data));
  check(msg.frame_id === 'world' && msg.poses.length === agents, `PosesInFrame has ${agents} poses`);
  break;
}

console.log(`${total - failures.length >= 0 ? '' : ''}mcap roundtrip: ${failures.length === 0 ? 'passed' : 'FAILED'} (${path}, ${bytes.byteLength} bytes)`);
process.exit(failures.length === 0 ? 0 : 1);
