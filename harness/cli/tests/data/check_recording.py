#!/usr/bin/env python3
"""Checks a hilbench recording with outside tools.

usage: check_recording.py DBC MCAP [CANDUMP]

- Reads every message of every channel of MCAP with the `mcap` package and decodes it: a
  protobuf one with `mcap-protobuf-support`'s decoder (from the schema in the file alone), a JSON
  one with json; prints `TOPICS n`, `ENCODINGS` and the message encodings seen, and
  `INTERRUPTED true|false` from /run/result.
- With CANDUMP: decodes every line with cantools and the DBC, and compares, per DBC message, the
  sequence of decoded values with the values the run recorded on its own `/<case>/trialK/<Message>`
  channels: the same number, the same values (exactly: the run records what it decoded from the
  frame on the wire) at the same times (the frame's wire time, to the log's microsecond).
  Prints `MATCHED n` (frames compared).
Exits non-zero with a message on any mismatch.
"""
import json
import re
import sys
from collections import defaultdict

import cantools
from mcap.decoder import DecoderFactory as McapDecoderFactory
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory


class JsonDecoderFactory(McapDecoderFactory):
    """JSON messages as dicts (mcap ships no JSON decoder)."""

    def decoder_for(self, message_encoding, schema):
        return json.loads if message_encoding == "json" else None


def as_dict(decoded):
    """A decoded message as {name: value}: a protobuf message's fields by json_name (a field
    left out of the message, its default, included), a JSON message as it is."""
    if isinstance(decoded, dict):
        return decoded
    return {f.json_name: getattr(decoded, f.name) for f in decoded.DESCRIPTOR.fields}


dbc_path, mcap_path = sys.argv[1], sys.argv[2]
candump_path = sys.argv[3] if len(sys.argv) > 3 else None
db = cantools.database.load_file(dbc_path)

recorded = defaultdict(list)  # (trial prefix, message) -> [values dict]
topics = set()
encodings = set()
interrupted = None
with open(mcap_path, "rb") as f:
    reader = make_reader(f, decoder_factories=[ProtobufDecoderFactory(), JsonDecoderFactory()])
    for schema, channel, message, decoded in reader.iter_decoded_messages():
        topics.add(channel.topic)
        encodings.add(channel.message_encoding)
        body = as_dict(decoded)
        if channel.topic == "/run/result":
            interrupted = body.get("interrupted")
            continue
        parts = channel.topic.strip("/").split("/")
        if len(parts) == 3:
            recorded[(parts[0], parts[1], parts[2])].append(body)
print("TOPICS", len(topics))
print("ENCODINGS", " ".join(sorted(encodings)))
print("INTERRUPTED", "true" if interrupted else "false")

if candump_path:
    line_re = re.compile(r"^\((\d+\.\d{6})\) (\S+) ([0-9A-F]{3}|[0-9A-F]{8})#([0-9A-F]*)$")
    decoded = defaultdict(list)  # (iface, message) -> [values dict]
    with open(candump_path) as f:
        for n, line in enumerate(f, 1):
            m = line_re.match(line.strip())
            if not m:
                sys.exit(f"candump line {n} does not parse: {line!r}")
            frame_id = int(m.group(3), 16)
            try:
                msg = db.get_message_by_frame_id(frame_id)
            except KeyError:
                sys.exit(f"candump line {n}: id {frame_id:#x} not in the DBC")
            values = msg.decode(bytes.fromhex(m.group(4)), decode_choices=False)
            decoded[(m.group(2), msg.name)].append((float(m.group(1)), values))
    # One trial in the run: the log's iface is can0 and the MCAP has one case/trial prefix.
    prefixes = sorted({(c, t) for (c, t, _) in recorded})
    if len(prefixes) != 1:
        sys.exit(f"expected one recorded trial, found {prefixes}")
    case, trial = prefixes[0]
    matched = 0
    for (iface, name), frames in decoded.items():
        ours = recorded.get((case, trial, name), [])
        if len(ours) != len(frames):
            sys.exit(f"{name}: cantools decoded {len(frames)} frames, the run recorded {len(ours)}")
        msg = db.get_message_by_name(name)
        for k, ((t_s, theirs), mine) in enumerate(zip(frames, ours)):
            if abs(mine["t_ns"] / 1e9 - t_s) > 0.5e-6:
                sys.exit(f"{name}[{k}]: on the wire at {t_s} s, recorded at {mine['t_ns']} ns")
            for sig in msg.signals:
                a, b = float(theirs[sig.name]), float(mine[sig.name])
                if a != b:
                    sys.exit(f"{name}[{k}].{sig.name}: cantools {a!r}, run {b!r}")
            matched += 1
    print("MATCHED", matched)
