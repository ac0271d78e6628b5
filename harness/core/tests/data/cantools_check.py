#!/usr/bin/env python3
"""Cross-check hilbench's DBC codec against cantools. Run by tests/dbc_cantools.rs.

usage: cantools_check.py DBC OURS THEIRS SEED

OURS is written by the Rust test, one record per line:
    MSG <name> <dbc_raw_id> <dlc> <cycle_ms or ->      what our parser made of each message
    CASE <name> <hex bytes> <signal>=<value> ...        values we encoded, and the bytes we got

For every MSG the script checks cantools' id, extended flag, length and cycle time. For every
CASE it checks both ways: cantools decodes our bytes to our values (within factor/2), and
cantools encodes our values to our bytes.

It then writes THEIRS: for each message, seeded random raw values encoded by cantools, as
    CASE <name> <hex bytes> <signal>=<value cantools decodes> ...
which the Rust test decodes with our codec and re-encodes.

Exit status 0 when everything matched, 1 on any mismatch (each printed), 2 on bad usage.
"""

import math
import random
import sys

import cantools


def fail(problems, text):
    problems.append(text)
    print("MISMATCH " + text)


def raw_bounds(sig):
    """Integer raw range of a signal: its bit width, narrowed by [min|max] when cantools has one."""
    if sig.is_signed:
        lo, hi = -(1 << (sig.length - 1)), (1 << (sig.length - 1)) - 1
    else:
        lo, hi = 0, (1 << sig.length) - 1
    scale, offset = sig.scale, sig.offset
    if sig.minimum is not None and sig.maximum is not None and sig.minimum < sig.maximum:
        r1 = (sig.minimum - offset) / scale
        r2 = (sig.maximum - offset) / scale
        lo = max(lo, math.ceil(min(r1, r2) - 1e-9))
        hi = min(hi, math.floor(max(r1, r2) + 1e-9))
    return lo, hi


def check_messages(db, lines, problems):
    for fields in lines:
        name, raw_id, dlc, cycle = fields[1], int(fields[2]), int(fields[3]), fields[4]
        try:
            msg = db.get_message_by_name(name)
        except KeyError:
            fail(problems, f"{name}: cantools has no such message")
            continue
        extended = bool(raw_id & (1 << 31))
        if (msg.frame_id, msg.is_extended_frame) != (raw_id & 0x1FFFFFFF, extended):
            fail(problems, f"{name}: id {raw_id:#x} vs cantools {msg.frame_id:#x} ext={msg.is_extended_frame}")
        if msg.length != dlc:
            fail(problems, f"{name}: dlc {dlc} vs cantools {msg.length}")
        theirs = "-" if msg.cycle_time is None else str(msg.cycle_time)
        if theirs != cycle:
            fail(problems, f"{name}: cycle time {cycle} vs cantools {theirs}")
    ours = {f[1] for f in lines}
    for msg in db.messages:
        if msg.name not in ours:
            fail(problems, f"{msg.name}: in cantools but not in our parse")


def parse_case(fields):
    name, data = fields[1], bytes.fromhex(fields[2])
    values = {}
    for kv in fields[3:]:
        k, v = kv.split("=", 1)
        values[k] = float(v)
    return name, data, values


def check_cases(db, lines, problems):
    for n, fields in enumerate(lines):
        name, data, values = parse_case(fields)
        msg = db.get_message_by_name(name)
        where = f"case {n} {name} {data.hex()}"
        decoded = msg.decode(data, decode_choices=False, scaling=True)
        for sig in msg.signals:
            ours = values[sig.name]
            got = float(decoded[sig.name])
            if abs(got - ours) > abs(sig.scale) / 2 * (1 + 1e-9):
                fail(problems, f"{where}: cantools decodes {sig.name}={got!r}, we encoded {ours!r}")
        try:
            encoded = msg.encode(values, scaling=True, strict=True)
        except Exception as e:  # noqa: BLE001 - report whatever cantools raises
            fail(problems, f"{where}: cantools cannot encode {values}: {e}")
            continue
        if bytes(encoded) != data:
            fail(problems, f"{where}: cantools encodes {bytes(encoded).hex()}, we encoded {data.hex()}")


def write_theirs(db, path, seed, per_message=200):
    rng = random.Random(seed)
    out = []
    for msg in db.messages:
        for _ in range(per_message):
            values = {}
            for sig in msg.signals:
                lo, hi = raw_bounds(sig)
                raw = rng.randint(lo, hi)
                if sig.length > 53:
                    # Keep the raw value exact in an f64, as the Rust side must hold it in one.
                    low = sig.length - 53
                    raw = (raw >> low) << low
                values[sig.name] = raw * sig.scale + sig.offset
            data = bytes(msg.encode(values, scaling=True, strict=True))
            decoded = msg.decode(data, decode_choices=False, scaling=True)
            parts = [f"{s.name}={decoded[s.name]!r}" for s in msg.signals]
            out.append(f"CASE {msg.name} {data.hex()} " + " ".join(parts))
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(out) + "\n")
    return len(out)


def main(argv):
    if len(argv) != 5:
        print(__doc__)
        return 2
    dbc, ours_path, theirs_path, seed = argv[1], argv[2], argv[3], int(argv[4])
    db = cantools.database.load_file(dbc, strict=True)
    with open(ours_path, encoding="utf-8") as f:
        lines = [line.split() for line in f if line.strip()]
    problems = []
    msgs = [f for f in lines if f[0] == "MSG"]
    cases = [f for f in lines if f[0] == "CASE"]
    check_messages(db, msgs, problems)
    check_cases(db, cases, problems)
    written = write_theirs(db, theirs_path, seed)
    print(f"cantools {cantools.__version__}: {len(msgs)} messages, {len(cases)} of our frames checked, "
          f"{written} cantools frames written, {len(problems)} mismatches")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
