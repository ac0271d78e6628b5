#!/usr/bin/env python3
"""The 003 servo PI as a child process over hilbench's stdio line protocol (no dependencies).

The same law, defaults and operation order as controllers/src/servo_pi.rs; one
process per trial, so it starts fresh each time. Protocol: docs/dut-protocols.md.

    hilbench run --dut exec:'python3 dut-adapters/python/servo_pi_stdio.py KP KI' ...
"""

import math
import struct
import sys

SERVO_COMMAND, SERVO_FEEDBACK, SERVO_SETPOINT, DUT_HEARTBEAT = 0x020, 0x100, 0x110, 0x701
HEARTBEAT_PERIOD_NS = 100_000_000   # DutHeartbeat GenMsgCycleTime, servo.dbc
TS_S, A, B, D = 0.005, 280.0 / 5.0, 90.0 / 280.0, 5.0 / 1023.0   # 003 6.2, eqs. (8), (10), (12)
NULL_OFFSET, OUTPUT_LIMIT = -7.2, 90.0                           # 003 4.2, 3.2.2


def main():
    kp, ki = float(sys.argv[1]), float(sys.argv[2])
    integral = 0.0
    counts = setpoint = None
    hb_next_ns, hb_count = 0, 0
    out = sys.stdout
    while True:
        line = sys.stdin.readline()
        if not line:
            return 0                      # the harness closed our stdin
        w = line.split()
        if not w:
            continue
        verb = w[0]
        if verb == "hello":
            out.write("ready servo-pi-stdio 1\n")
            out.flush()
        elif verb == "tick":
            k, now_ns = int(w[1]), int(w[2])
        elif verb == "frame":             # frame T_NS ID DATAHEX
            ident, data = int(w[2], 16), bytes.fromhex(w[3] if len(w) > 3 else "")
            if ident == SERVO_FEEDBACK and len(data) >= 2:
                counts = struct.unpack_from("<H", data)[0] * 1.0 + 0.0
            elif ident == SERVO_SETPOINT and len(data) >= 2:
                setpoint = struct.unpack_from("<h", data)[0] * 0.01 + 0.0
        elif verb == "end":
            if counts is None or setpoint is None:
                write = NULL_OFFSET
            else:
                e = B * (setpoint - A * D * counts)
                u = kp * e + integral
                sat = min(max(u, -OUTPUT_LIMIT), OUTPUT_LIMIT)
                if not (sat != u and math.copysign(1.0, e) == math.copysign(1.0, u)):
                    integral += ki * TS_S * e
                write = min(max(sat + NULL_OFFSET, -90.0), 90.0)
            raw = round(write / 0.01)
            out.write(f"frame {SERVO_COMMAND:03X} {struct.pack('<h', raw).hex().upper()}\n")
            if now_ns >= hb_next_ns:
                out.write(f"frame {DUT_HEARTBEAT:03X} {hb_count % 256:02X}\n")
                hb_count += 1
                hb_next_ns += HEARTBEAT_PERIOD_NS
            out.write(f"done {k}\n")
            out.flush()
        elif verb == "bye":
            return 0


if __name__ == "__main__":
    sys.exit(main())
