#!/usr/bin/env python3
"""The 003 servo PI as an external controller over socketcand, in lockstep or in real time.

The same law and defaults as controllers/src/servo_pi.rs (Accarino 2014, sections
3.2 and 4.2), computed in the same order of floating-point operations, so a lockstep run gives
the same commands as the in-process controller. It speaks python-can's `socketcand` interface
to the harness (`hilbench serve`), which sends each tick's frames and then HarnessSync; the
controller answers with ServoCommand (and DutHeartbeat when due) and then DutSyncAck.
Protocol: docs/dut-protocols.md.

With --realtime (for `hilbench run --dut socketcand --realtime`) there is no HarnessSync: the
controller runs on its own clock, as firmware does, and answers each ServoFeedback frame at once
with a ServoCommand, sending DutHeartbeat every 100 ms of the wall clock. Nothing on the link
marks a trial boundary in real time, so it starts a fresh PI when HarnessHeartbeat's alive
counter starts again from 0 (the harness restarts it every trial).

The end of the run: the harness closes the connection, and python-can does not notice (recv()
returns None, forever with timeout=None). So the controller peeks at the socket when recv()
times out, and treats a send that fails with a broken pipe as the end too; either way it exits 0.
A guide: docs/write-your-own-controller.md.

    python3 servo_pi_socketcand.py KP KI [--realtime] [--host 127.0.0.1] [--port 29536]
                                         [--channel vcan0]

Frame layouts are those of scenarios/servo/servo.dbc (Intel little-endian), hand-packed.
"""

import argparse
import math
import socket
import struct
import sys
import time

import can

# scenarios/servo/servo.dbc
SERVO_COMMAND = 0x020     # servo_write: 0|16@1- (0.01,0) [-90|90]
SERVO_FEEDBACK = 0x100    # pot_adc_counts: 0|16@1+ (1,0) [0|1023]
SERVO_SETPOINT = 0x110    # setpoint_deg: 0|16@1- (0.01,0)
DUT_HEARTBEAT = 0x701     # dut_alive_counter: 0|8@1+, GenMsgCycleTime 100 ms
HARNESS_HEARTBEAT = 0x700 # harness_alive_counter: 0|8@1+, from 0 at the start of every trial
HARNESS_SYNC = 0x7F0      # tick u32 LE, trial u16 LE, flags u8
DUT_SYNC_ACK = 0x7F1      # tick u32 LE
FLAG_FIRST_TICK, FLAG_TRIAL_OVER = 1, 2
HEARTBEAT_PERIOD_US = 100_000

# servo_pi.rs Params::default(), with its sources (003).
TS_S = 0.005              # sample time, section 6.2
A = 280.0 / 5.0           # V -> deg, eq. (8)
B = 90.0 / 280.0          # deg -> speed scale, eq. (10)
D = 5.0 / 1023.0          # ADC code -> V, eq. (12)
NULL_OFFSET = -7.2        # servo null, section 4.2
OUTPUT_LIMIT = 90.0       # continuous-servo-write range, section 3.2.2


class Pi:
    """Discrete PI with clamping anti-windup (servo_pi.rs `Pi::update`, same operation order)."""

    def __init__(self, kp, ki):
        self.kp, self.ki, self.integral = kp, ki, 0.0

    def update(self, counts, setpoint_deg):
        measured_deg = A * D * counts
        e = B * (setpoint_deg - measured_deg)
        u = self.kp * e + self.integral
        sat = min(max(u, -OUTPUT_LIMIT), OUTPUT_LIMIT)
        saturated = sat != u
        # Rust's f64::signum is copysign(1, x): +0.0 -> 1, -0.0 -> -1.
        if not (saturated and math.copysign(1.0, e) == math.copysign(1.0, u)):
            self.integral += self.ki * TS_S * e
        return min(max(sat + NULL_OFFSET, -90.0), 90.0)


def server_closed(bus):
    """python-can's recv() returns None forever once the server has closed: peek at the socket."""
    sock = getattr(bus, "_SocketCanDaemonBus__socket", None)
    if sock is None:
        return False
    try:
        return sock.recv(1, socket.MSG_PEEK | socket.MSG_DONTWAIT) == b""
    except BlockingIOError:
        return False
    except OSError:
        return True


def message(arbitration_id, data):
    return can.Message(arbitration_id=arbitration_id, data=data, is_extended_id=False)


class ServerGone(Exception):
    """The harness closed the connection: the run is over."""


def send(bus, arbitration_id, data):
    try:
        bus.send(message(arbitration_id, data))
    except OSError as e:          # BrokenPipeError, ConnectionResetError: the harness has gone
        raise ServerGone() from e


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("kp", type=float)
    ap.add_argument("ki", type=float)
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--port", type=int, default=29536)
    ap.add_argument("--channel", default="vcan0")
    ap.add_argument("--realtime", action="store_true",
                    help="no lockstep: answer each feedback frame at once")
    args = ap.parse_args()

    bus = can.Bus(interface="socketcand", host=args.host, port=args.port, channel=args.channel)
    pi = Pi(args.kp, args.ki)
    counts = setpoint = None          # latest values, as the in-process controller keeps them
    new_counts = new_setpoint = None  # values that arrived since the last HarnessSync
    hb_next_us, hb_count = 0, 0
    last_harness_alive = None         # real time: HarnessHeartbeat's counter, to see a new trial
    try:
        while True:
            try:
                msg = bus.recv(timeout=0.2)
            except can.CanError as e:  # e.g. an `< error … >` line from the server
                print(f"servo_pi_socketcand: {e}", file=sys.stderr)
                return 1
            if msg is None:
                if server_closed(bus):
                    return 0
                continue
            if msg.is_error_frame:
                continue
            i, data = msg.arbitration_id, bytes(msg.data)
            if args.realtime:
                if i == HARNESS_HEARTBEAT and len(data) >= 1:
                    alive = data[0]
                    if alive == 0 and last_harness_alive not in (None, 255):
                        # The counter started again: a new trial, so a fresh controller.
                        pi = Pi(args.kp, args.ki)
                        counts = setpoint = None
                        hb_next_us, hb_count = 0, 0
                    last_harness_alive = alive
                elif i == SERVO_SETPOINT and len(data) >= 2:
                    setpoint = struct.unpack_from("<h", data)[0] * 0.01 + 0.0
                elif i == SERVO_FEEDBACK and len(data) >= 2:
                    counts = struct.unpack_from("<H", data)[0] * 1.0 + 0.0
                    write = NULL_OFFSET if setpoint is None else pi.update(counts, setpoint)
                    send(bus, SERVO_COMMAND, struct.pack("<h", round(write / 0.01)))
                    now_us = time.monotonic_ns() // 1000
                    if now_us >= hb_next_us:
                        send(bus, DUT_HEARTBEAT, bytes([hb_count % 256]))
                        hb_count += 1
                        hb_next_us = now_us + HEARTBEAT_PERIOD_US
                continue
            if i == SERVO_FEEDBACK and len(data) >= 2:
                new_counts = struct.unpack_from("<H", data)[0] * 1.0 + 0.0
            elif i == SERVO_SETPOINT and len(data) >= 2:
                new_setpoint = struct.unpack_from("<h", data)[0] * 0.01 + 0.0
            elif i == HARNESS_SYNC and len(data) >= 7:
                tick, _trial, flags = struct.unpack_from("<IHB", data)
                if flags & FLAG_TRIAL_OVER:   # not answered
                    new_counts = new_setpoint = None
                    continue
                if flags & FLAG_FIRST_TICK:   # a new trial: a fresh controller
                    pi = Pi(args.kp, args.ki)
                    counts, setpoint = new_counts, new_setpoint
                    hb_next_us, hb_count = 0, 0
                else:
                    counts = counts if new_counts is None else new_counts
                    setpoint = setpoint if new_setpoint is None else new_setpoint
                new_counts = new_setpoint = None
                # Until both a reading and a setpoint have arrived, hold the servo at its null.
                if counts is None or setpoint is None:
                    write = NULL_OFFSET
                else:
                    write = pi.update(counts, setpoint)
                raw = round(write / 0.01)     # ties to even, as the harness's DBC codec
                send(bus, SERVO_COMMAND, struct.pack("<h", raw))
                now_us = round(msg.timestamp * 1e6)  # the sync's timestamp is the tick's time
                if now_us >= hb_next_us:
                    send(bus, DUT_HEARTBEAT, bytes([hb_count % 256]))
                    hb_count += 1
                    hb_next_us += HEARTBEAT_PERIOD_US
                send(bus, DUT_SYNC_ACK, struct.pack("<I", tick))
    except ServerGone:
        return 0
    finally:
        bus.shutdown()


if __name__ == "__main__":
    sys.exit(main())
