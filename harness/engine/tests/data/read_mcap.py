"""Reads a hilbench MCAP recording with the python `mcap` package and checks it.

Usage: read_mcap.py RECORDING.mcap SCENARIO.toml

Checks, failing with a message and exit status 1 on the first problem:
- every channel is JSON-encoded with a `jsonschema` schema that is a JSON object schema;
- every message is JSON without NaN or Infinity tokens, and matches its channel's schema in a
  simple way: it is an object, the required keys exist, no keys beyond the properties when
  `additionalProperties` is false, each value has one of its property's types (integer, number,
  null, boolean, string, array of integers, object);
- `t_ns`, when present, equals the message's log time; publish time equals log time; sequence
  numbers count from 0 per channel;
- there is exactly one attachment, whose bytes are SCENARIO.toml's, with media type
  application/toml and SCENARIO.toml's file name.

Prints, for the Rust test to compare:
    HEADER profile='' library='hilbench X.Y.Z'
    ATTACHMENT step.toml application/toml matches
    METADATA hilbench key=value key=value ...
    TOPIC /topic count          (one line per topic, sorted)
    CHECKED n messages on m topics
"""

import json
import os
import sys

from mcap.reader import make_reader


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


def main():
    if len(sys.argv) != 3:
        fail("usage: read_mcap.py RECORDING.mcap SCENARIO.toml")
    path, scenario_path = sys.argv[1], sys.argv[2]
    with open(scenario_path, "rb") as f:
        scenario = f.read()

    with open(path, "rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        print(f"HEADER profile={header.profile!r} library={header.library!r}")

        counts = {}
        schemas = {}
        next_seq = {}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            topic = channel.topic
            if channel.message_encoding != "json":
                fail(f"{topic}: message encoding {channel.message_encoding!r}")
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

    for topic in sorted(counts):
        print(f"TOPIC {topic} {counts[topic]}")
    print(f"CHECKED {sum(counts.values())} messages on {len(counts)} topics")


if __name__ == "__main__":
    main()
