"""Reads a hilbench MCAP recording with the python `mcap` package and checks it.

Usage: read_mcap.py RECORDING.mcap SCENARIO.toml [DUMP.txt]

Checks, failing with a message and exit status 1 on the first problem:
- every channel is protobuf with a `protobuf` schema, or JSON with a `jsonschema` schema that is a
  JSON object schema;
- every protobuf message decodes with the published decoder (`mcap-protobuf-support`'s
  DecoderFactory, from the schema's FileDescriptorSet alone), the schema names the message, and
  re-encoding the decoded message gives back the recorded bytes (the recording is in protobuf's
  canonical encoding);
- every JSON message is JSON without NaN or Infinity tokens, and matches its channel's schema in
  a simple way: it is an object, the required keys exist, no keys beyond the properties when
  `additionalProperties` is false, each value has one of its property's types (integer, number,
  null, boolean, string, array of integers, object);
- `t_ns`, when present, equals the message's log time; publish time equals log time; sequence
  numbers count from 0 per channel;
- there is exactly one attachment, whose bytes are SCENARIO.toml's, with media type
  application/toml and SCENARIO.toml's file name;
- the file has a summary, so the messages above were read through its chunk indexes (the
  indexed path, as Foxglove reads); its statistics count every message, per channel too, and
  every chunk; a front-to-back read without the summary (chunk CRCs checked) gives the same
  messages in the same order, and a read in log time order gives them all, in log time order.

With DUMP.txt, writes every message decoded, one line per message in file order, for the Rust
test to compare with what it recorded: `topic sequence name=value …`, the fields in schema order
(a protobuf message's by number, named by json_name; a JSON message's as written), each value as
`true`/`false`, an integer in decimal, a double as `d:` and its IEEE 754 bits in hex, `null`,
bytes (or a JSON list of bytes) as `x:` and hex, a string as JSON; a result (a JSON schema
without properties) as `json=` and the object as compact JSON with sorted keys.

Prints, for the Rust test to compare:
    HEADER profile='' library='hilbench X.Y.Z'
    ATTACHMENT step.toml application/toml matches
    METADATA hilbench key=value key=value ...
    TOPIC /topic count          (one line per topic, sorted)
    CHECKED n messages on m topics
    SUMMARY n messages in k chunks; the indexed reads match the stream
"""

import json
import os
import struct
import sys

from mcap.reader import NonSeekingReader, SeekingReader, make_reader
from mcap_protobuf.decoder import DecoderFactory


def fail(msg):
    print(f"FAIL {msg}", file=sys.stderr)
    sys.exit(1)


def reject_constant(name):
    raise ValueError(f"non-JSON number {name}")


def type_ok(t, v, prop):
    if t == "integer":
        return isinstance(v, int) and not isinstance(v, bool)
    if t == "number":
        return isinstance(v, (int, float)) and not isinstance(v, bool)
    if t == "null":
        return v is None
    if t == "boolean":
        return isinstance(v, bool)
    if t == "string":
        return isinstance(v, str)
    if t == "object":
        return isinstance(v, dict)
    if t == "array":
        if not isinstance(v, list):
            return False
        if "maxItems" in prop and len(v) > prop["maxItems"]:
            return False
        items = prop.get("items")
        if items is None:
            return True
        return all(check_value(items, x) for x in v)
    return False


def check_value(prop, v):
    types = prop.get("type")
    if types is None:
        return True
    if isinstance(types, str):
        types = [types]
    if not any(type_ok(t, v, prop) for t in types):
        return False
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        if "minimum" in prop and v < prop["minimum"]:
            return False
        if "maximum" in prop and v > prop["maximum"]:
            return False
    return True


def check_message(topic, schema, msg):
    if not isinstance(msg, dict):
        fail(f"{topic}: message is not an object: {msg!r}")
    props = schema.get("properties", {})
    for key in schema.get("required", []):
        if key not in msg:
            fail(f"{topic}: required key {key!r} missing in {msg!r}")
    if schema.get("additionalProperties") is False:
        for key in msg:
            if key not in props:
                fail(f"{topic}: key {key!r} not in the schema: {msg!r}")
    for key, value in msg.items():
        if key in props and not check_value(props[key], value):
            fail(f"{topic}: {key}={value!r} does not match {props[key]!r}")


def show(v):
    """A decoded value as the dump writes it."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "d:%016x" % struct.unpack("<Q", struct.pack("<d", v))[0]
    if v is None:
        return "null"
    if isinstance(v, (bytes, bytearray)):
        return "x:" + bytes(v).hex()
    if isinstance(v, list) and all(isinstance(x, int) and 0 <= x <= 255 for x in v):
        return "x:" + bytes(v).hex()
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    return json.dumps(v, sort_keys=True, separators=(",", ":"), ensure_ascii=False)


def proto_fields(msg):
    """A decoded protobuf message's fields, (json_name, value), in field-number order; a field
    left out of the message (its default) has its default value, as proto3 says."""
    fields = sorted(msg.DESCRIPTOR.fields, key=lambda f: f.number)
    return [(f.json_name, getattr(msg, f.name)) for f in fields]


def main():
    if len(sys.argv) not in (3, 4):
        fail("usage: read_mcap.py RECORDING.mcap SCENARIO.toml [DUMP.txt]")
    path, scenario_path = sys.argv[1], sys.argv[2]
    dump = open(sys.argv[3], "w", encoding="utf-8") if len(sys.argv) == 4 else None
    with open(scenario_path, "rb") as f:
        scenario = f.read()

    with open(path, "rb") as f:
        reader = make_reader(f)
        if not isinstance(reader, SeekingReader):
            fail(f"make_reader gave a {type(reader).__name__}, not a SeekingReader")
        summary = reader.get_summary()
        if summary is None:
            fail("no summary section")
        header = reader.get_header()
        print(f"HEADER profile={header.profile!r} library={header.library!r}")

        counts = {}
        schemas = {}
        next_seq = {}
        protobuf = DecoderFactory()
        decoders = {}
        per_channel = {}
        indexed = []
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            topic = channel.topic
            per_channel[channel.id] = per_channel.get(channel.id, 0) + 1
            indexed.append((topic, message.sequence, message.log_time, bytes(message.data)))
            if channel.message_encoding == "protobuf":
                if schema is None or schema.encoding != "protobuf":
                    fail(f"{topic}: protobuf messages without a protobuf schema")
                if channel.id not in decoders:
                    try:
                        decoders[channel.id] = protobuf.decoder_for("protobuf", schema)
                    except Exception as e:  # the decoder's errors are not one class
                        fail(f"{topic}: schema {schema.name!r} does not load: {e}")
                try:
                    decoded = decoders[channel.id](message.data)
                except Exception as e:
                    fail(f"{topic}: message does not decode ({e}): {message.data!r}")
                if decoded.DESCRIPTOR.full_name != schema.name:
                    fail(f"{topic}: decoded as {decoded.DESCRIPTOR.full_name}, schema {schema.name}")
                if decoded.SerializeToString() != message.data:
                    fail(f"{topic}: re-encoded {decoded.SerializeToString()!r} != {message.data!r}")
                fields = proto_fields(decoded)
                msg = dict(fields)
            elif channel.message_encoding == "json":
                if schema is None or schema.encoding != "jsonschema":
                    fail(f"{topic}: no jsonschema schema")
                if channel.id not in schemas:
                    try:
                        parsed = json.loads(schema.data)
                    except ValueError as e:
                        fail(f"{topic}: schema is not JSON: {e}")
                    if parsed.get("type") != "object":
                        fail(f"{topic}: schema is not an object schema: {parsed!r}")
                    schemas[channel.id] = parsed
                try:
                    msg = json.loads(message.data, parse_constant=reject_constant)
                except ValueError as e:
                    fail(f"{topic}: message is not JSON ({e}): {message.data!r}")
                check_message(topic, schemas[channel.id], msg)
                if "properties" in schemas[channel.id]:
                    fields = list(msg.items())
                else:  # a result: any object, dumped whole
                    fields = [("json", msg)]
            else:
                fail(f"{topic}: message encoding {channel.message_encoding!r}")
            if dump:
                line = " ".join(f"{k}={show(v)}" for k, v in fields)
                dump.write(f"{topic} {message.sequence} {line}\n")
            if "t_ns" in msg and msg["t_ns"] != message.log_time:
                fail(f"{topic}: t_ns {msg['t_ns']} but log time {message.log_time}")
            if message.publish_time != message.log_time:
                fail(f"{topic}: publish time {message.publish_time} != log time {message.log_time}")
            want = next_seq.get(channel.id, 0)
            if message.sequence != want:
                fail(f"{topic}: sequence {message.sequence}, expected {want}")
            next_seq[channel.id] = want + 1
            counts[topic] = counts.get(topic, 0) + 1

        attachments = list(reader.iter_attachments())
        if len(attachments) != 1:
            fail(f"{len(attachments)} attachments, expected 1")
        att = attachments[0]
        if att.data != scenario:
            fail(f"attachment {att.name!r} differs from {scenario_path}")
        if att.media_type != "application/toml":
            fail(f"attachment media type {att.media_type!r}")
        if att.name != os.path.basename(scenario_path):
            fail(f"attachment name {att.name!r}, expected {os.path.basename(scenario_path)!r}")
        print(f"ATTACHMENT {att.name} {att.media_type} matches")

        for meta in reader.iter_metadata():
            pairs = " ".join(f"{k}={v}" for k, v in sorted(meta.metadata.items()))
            print(f"METADATA {meta.name} {pairs}")

        by_time = [
            (channel.topic, message.sequence, message.log_time, bytes(message.data))
            for _, channel, message in reader.iter_messages(log_time_order=True)
        ]

    stats = summary.statistics
    if stats is None:
        fail("no statistics in the summary")
    if stats.message_count != len(indexed):
        fail(f"statistics count {stats.message_count} messages, read {len(indexed)}")
    if dict(stats.channel_message_counts) != per_channel:
        fail(f"statistics per channel {dict(stats.channel_message_counts)} != {per_channel}")
    if stats.chunk_count != len(summary.chunk_indexes) or stats.chunk_count == 0:
        fail(f"statistics count {stats.chunk_count} chunks, {len(summary.chunk_indexes)} indexed")
    times = [m[2] for m in by_time]
    if times != sorted(times) or sorted(by_time) != sorted(indexed):
        fail("reading in log time order does not give every message in log time order")
    with open(path, "rb") as f:
        stream = [
            (channel.topic, message.sequence, message.log_time, bytes(message.data))
            for _, channel, message in NonSeekingReader(f, validate_crcs=True).iter_messages(
                log_time_order=False
            )
        ]
    if stream != indexed:
        fail("the indexed read differs from the front-to-back read")

    if dump:
        dump.close()
    for topic in sorted(counts):
        print(f"TOPIC {topic} {counts[topic]}")
    print(f"CHECKED {sum(counts.values())} messages on {len(counts)} topics")
    print(
        f"SUMMARY {stats.message_count} messages in {stats.chunk_count} chunks; "
        "the indexed reads match the stream"
    )


if __name__ == "__main__":
    main()
