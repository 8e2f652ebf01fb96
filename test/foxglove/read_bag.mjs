// Copyright 2026 softfinger_ros developers
// SPDX-License-Identifier: Apache-2.0
// Reads an MCAP bag the way Foxglove does: @mcap/core's stream reader (zstd/lz4 chunks, CRCs
// checked), @foxglove/rosmsg's ROS 2 parser of each channel's embedded ros2msg schema, and
// @foxglove/rosmsg2-serialization's CDR MessageReader. Prints one JSON object: per topic the
// schema name, the message count, whether every message decoded to its exact end, and the
// decoded markers of the last /…grasp_markers message (ns, id, type, action, pose, scale,
// point count, text), for test/test_foxglove_decoders.py to compare with Python's decoding.
import { readFileSync } from "node:fs";
import { McapStreamReader } from "@mcap/core";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import zstd from "@foxglove/wasm-zstd";
import lz4 from "@foxglove/wasm-lz4";

await zstd.isLoaded;
await lz4.isLoaded;
const reader = new McapStreamReader({
  decompressHandlers: {
    zstd: (data, size) => zstd.decompress(data, Number(size)),
    lz4: (data, size) => lz4(data, Number(size)),
  },
});
reader.append(readFileSync(process.argv[2]));
const schemas = new Map();
const channels = new Map();
const topics = {};
let lastMarkers = null;
for (let record; (record = reader.nextRecord()); ) {
  if (record.type === "Schema") {
    schemas.set(record.id, record);
  } else if (record.type === "Channel") {
    const schema = schemas.get(record.schemaId);
    const text = new TextDecoder().decode(schema.data);
    channels.set(record.id, {
      topic: record.topic,
      schema: schema.name,
      encoding: `${schema.encoding}/${record.messageEncoding}`,
      reader: new MessageReader(parse(text, { ros2: true })),
    });
    // the summary section repeats the channels: keep the counts
    topics[record.topic] ??= { schema: schema.name, encoding: `${schema.encoding}/${record.messageEncoding}`,
                               count: 0, exact: true };
  } else if (record.type === "Message") {
    const channel = channels.get(record.channelId);
    const message = channel.reader.readMessage(record.data);
    const entry = topics[channel.topic];
    entry.count += 1;
    entry.exact &&= !channel.reader.lastReadHadTrailingBytes()
      && channel.reader.lastReadByteLength() === record.data.byteLength;
    if (channel.topic.endsWith("grasp_markers")) {
      lastMarkers = message.markers.map((m) => ({
        ns: m.ns, id: m.id, type: m.type, action: m.action, frame_id: m.header.frame_id,
        stamp: [m.header.stamp.sec, m.header.stamp.nanosec],
        position: [m.pose.position.x, m.pose.position.y, m.pose.position.z],
        orientation: [m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w],
        scale: [m.scale.x, m.scale.y, m.scale.z],
        color: [m.color.r, m.color.g, m.color.b, m.color.a],
        points: m.points.length, first_point: m.points.length ? [m.points[0].x, m.points[0].y, m.points[0].z] : null,
        text: m.text,
      }));
    }
  }
}
console.log(JSON.stringify({ done: reader.done(), topics, lastMarkers }));
