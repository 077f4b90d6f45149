"""Which UDP ports of a host answer from here: usage probe.py ADDRESS PORT...

Sends one datagram to each port from a connected socket and waits a second: a port with no
socket for it (or one kept to another interface) makes the kernel answer ICMP port
unreachable, which shows here as a refused connection; an open port takes the datagram
silently. Prints one JSON line {"PORT": "closed" | "open"}.
"""
import json
import socket
import sys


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
    print(json.dumps({port: probe(address, int(port)) for port in sys.argv[2:]}))


if __name__ == "__main__":
    main()
