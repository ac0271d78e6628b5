#!/usr/bin/env python3
"""A misbehaving socketcand client for the fault tests (harness/cli/tests/issue_14_isolation.rs).

Usage: socketcand_fault.py MODE HOST PORT

Connects, opens vcan0 in raw mode, then, per MODE:
  ok      answers every HarnessSync (0x7F0) with its DutSyncAck (0x7F1) and nothing else
  hang    reads everything and never answers
  flood   answers the first sync with frames only: `< send 020 2 30 fd >` for ever, no ack
  garbage answers the first sync with `< nonsense >`
  exit    closes the connection at the first sync
Raw sockets only: no python-can needed.
"""
import socket
import sys
import time


def main():
    mode, host, port = sys.argv[1], sys.argv[2], int(sys.argv[3])
    s = socket.create_connection((host, port))
    s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    buf = b""

    def element():
        nonlocal buf
        while b">" not in buf:
            chunk = s.recv(65536)
            if not chunk:
                sys.exit(0)
            buf += chunk
        end = buf.index(b">") + 1
        start = buf.index(b"<")
        e, buf = buf[start:end].decode(), buf[end:]
        return e

    assert element() == "< hi >"
    s.sendall(b"< open vcan0 >")
    assert element() == "< ok >"
    s.sendall(b"< rawmode >")
    assert element() == "< ok >"
    while True:
        e = element().split()
        # < frame ID SEC.USEC DATA >
        if len(e) < 4 or e[1] != "frame" or e[2].upper() != "7F0":
            continue
        data = bytes.fromhex(e[4]) if len(e) > 5 else b""
        if mode == "ok":
            tick = data[:4]
            s.sendall(b"< send 7F1 4 " + " ".join(f"{b:02x}" for b in tick).encode() + b" >")
        elif mode == "hang":
            time.sleep(3600)
        elif mode == "flood":
            msg = b"< send 020 2 30 fd >" * 256
            while True:
                s.sendall(msg)
        elif mode == "garbage":
            s.sendall(b"< nonsense >")
        elif mode == "exit":
            s.close()
            return


if __name__ == "__main__":
    try:
        main()
    except (BrokenPipeError, ConnectionResetError):
        pass
