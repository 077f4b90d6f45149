"""Which UDP ports of a host answer from here: usage probe.py ADDRESS PORT...

Sends one datagram to each port from a connected socket and waits a second: a port with no
socket for it (or one kept to another interface) makes the kernel answer ICMP port
unreachable, which shows here as a refused connection; an open port takes the datagram
silently. The kernel limits how many ICMP errors it sends a host (a burst of a few, then
one a second), so a port that seems open is tried again after a pause, three times in all.
Prints one JSON line {"PORT": "closed" | "open"}.
"""
import json
import socket
import sys
import time


def probe(address, port):
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.settimeout(1.0)
    s.connect((address, port))
    try:
        # An RTPS header with nothing after it: whoever takes it has nothing to act on.
        s.send(b"RTPS\x02\x04\x01\x0f" + bytes(12))
        s.recv(64)
        return "open"
    except ConnectionRefusedError:
        return "closed"
    except socket.timeout:
        return "open"
    finally:
        s.close()


def main():
    address = sys.argv[1]
    seen = {port: probe(address, int(port)) for port in sys.argv[2:]}
    for _ in range(2):
        for port in [p for p, v in seen.items() if v == "open"]:
            time.sleep(1.2)
            seen[port] = probe(address, int(port))
    print(json.dumps(seen))


if __name__ == "__main__":
    main()
