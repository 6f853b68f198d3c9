"""Discovery stays on this machine unless the user opts in: loopback and shared memory only.

``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` alone is not enough with rmw_fastrtps_cpp (Jazzy): it
limits discovery to loopback peers but still binds UDP sockets on 0.0.0.0 and on the LAN
address, so a host that names this machine in its ``ROS_STATIC_PEERS`` can discover our nodes,
read their topics, set parameters and publish commands. :func:`apply` (called when ``ptsmc_ros``
or ``sim_robot_node`` is imported, before rclpy) therefore replaces the LOCALHOST range by a Fast
DDS profile (``fastdds/loopback.xml``: shared memory plus UDPv4 on 127.0.0.1, no builtin
transports) with ``ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT``, so that rmw adds no transport
of its own. Local ROS 2 processes with the stock LOCALHOST setting still discover our nodes.

Left as the user set it: another range (SUBNET, OFF), ``ROS_STATIC_PEERS`` (the documented
multi-host opt-in), another rmw, or a Fast DDS profile of their own (then a warning says the
sockets are not restricted). :func:`check_sockets` fails closed once the node exists: a profile
Fast DDS could not load makes it fall back to its defaults, which listen on every interface.
"""
from __future__ import annotations

import ipaddress
import os
import re
import socket
import struct
from pathlib import Path

PROFILE_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"  # the name Fast DDS 2.14 reads
PROFILE_ENV_3X = "FASTDDS_DEFAULT_PROFILES_FILE"  # Fast DDS 3.x's (not read by 2.14)
#: Set to our profile's path when it is in effect (child processes recognise it as ours).
MARK_ENV = "PTSMC_LOOPBACK_PROFILE"
CWD_DEFAULT = "DEFAULT_FASTRTPS_PROFILES.xml"  # Fast DDS also loads this from the working directory
PROFILES = Path(__file__).resolve().parent / "fastdds"
LOOPBACK_PROFILE = PROFILES / "loopback.xml"

#: What :func:`apply` decided for this process (the start-up log line).
status = ""


def apply(env: os._Environ | dict = os.environ, profile: Path = LOOPBACK_PROFILE) -> bool:
    """Put this process (and its children) on loopback + shared memory when the range is LOCALHOST
    (also when unset: the project's default); True if in effect. ``profile``: the Fast DDS file
    (the demo passes one that also sets its writers' heartbeat)."""
    global status
    if env.get("ROS_LOCALHOST_ONLY") == "1" and not env.get("ROS_AUTOMATIC_DISCOVERY_RANGE"):
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"  # the old variable's intent
    rng = env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    ours = env.get(MARK_ENV)
    if ours and env.get(PROFILE_ENV) == ours and rng in ("SYSTEM_DEFAULT", "LOCALHOST") \
            and not env.get("ROS_STATIC_PEERS", "").strip():
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SYSTEM_DEFAULT"  # inherited from a parent (or set again)
        status = f"LOCALHOST (loopback and shared memory only; Fast DDS profile {ours})"
        return True
    if rng != "LOCALHOST":
        status = f"ROS_AUTOMATIC_DISCOVERY_RANGE={rng} (your choice): other hosts can reach these nodes"
        return False
    peers = env.get("ROS_STATIC_PEERS", "").strip()
    if peers:
        status = f"LOCALHOST + ROS_STATIC_PEERS={peers} (your choice): the listed hosts can reach these nodes"
        return False
    rmw = env.get("RMW_IMPLEMENTATION") or "rmw_fastrtps_cpp"
    if rmw != "rmw_fastrtps_cpp":
        status = f"LOCALHOST with {rmw}: sockets are restricted to loopback only with rmw_fastrtps_cpp"
        return False
    user = env.get(PROFILE_ENV) or env.get(PROFILE_ENV_3X)
    if not user and env.get("SKIP_DEFAULT_XML_FILE") != "1" and (Path.cwd() / CWD_DEFAULT).exists():
        user = str(Path.cwd() / CWD_DEFAULT)
    if user:
        status = (f"LOCALHOST with your Fast DDS profile {user}, used as given: sockets are not restricted to "
                  "loopback (add a UDPv4 transport with <interfaces><allowlist><interface name=\"127.0.0.1\"/>)")
        return False
    env[PROFILE_ENV] = env[MARK_ENV] = str(profile)
    env["SKIP_DEFAULT_XML_FILE"] = "1"
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SYSTEM_DEFAULT"  # else rmw adds a UDP transport on 0.0.0.0
    env.pop("ROS_LOCALHOST_ONLY", None)
    status = f"LOCALHOST (loopback and shared memory only; Fast DDS profile {profile})"
    return True


def in_effect(env: os._Environ | dict = os.environ) -> bool:
    return bool(env.get(MARK_ENV)) and env.get(PROFILE_ENV) == env.get(MARK_ENV)


def _address(hex_ip: str) -> str:
    if len(hex_ip) == 8:
        return socket.inet_ntop(socket.AF_INET, struct.pack("<I", int(hex_ip, 16)))
    return str(ipaddress.IPv6Address(b"".join(struct.pack("<I", int(hex_ip[i:i + 8], 16))
                                              for i in range(0, 32, 8))))


def sockets(pid: int | str = "self") -> list[tuple[str, str, int]]:
    """(protocol, local address, port) of every UDP/TCP socket of process ``pid`` (from /proc)."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            m = re.match(r"socket:\[(\d+)\]", os.readlink(f"/proc/{pid}/fd/{fd}"))
        except OSError:
            continue
        if m:
            inodes.add(m.group(1))
    found = []
    for proto in ("udp", "udp6", "tcp", "tcp6"):
        try:
            lines = Path(f"/proc/{pid}/net/{proto}").read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            fields = line.split()
            if fields[9] in inodes:
                address, port = fields[1].split(":")
                found.append((proto, _address(address), int(port, 16)))
    return found


def exposed(pid: int | str = "self") -> list[tuple[str, str, int]]:
    """The sockets of ``pid`` bound to something other than loopback."""
    return [s for s in sockets(pid) if not ipaddress.ip_address(s[1]).is_loopback and s[1] != "::ffff:127.0.0.1"]


def check_sockets() -> str | None:
    """Why this process is reachable from other hosts although the loopback profile should be in
    effect (None when it is not in effect, or when every socket is on loopback)."""
    if not in_effect():
        return None
    bad = exposed()
    if bad:
        return (f"the loopback-only Fast DDS profile {os.environ.get(PROFILE_ENV)} is not in effect: sockets on "
                f"{sorted({a for _, a, _ in bad})} (did Fast DDS print XMLPARSER errors?)")
    return None
