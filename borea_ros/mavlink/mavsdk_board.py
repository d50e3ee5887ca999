"""The Borea board with MAVSDK's MAVLink stack: the project's plant, sensors and board rules behind
MAVSDK (PyPI ``mavsdk``, C++ core) in the autopilot role.

An independent MAVLink implementation on the vehicle side of the link, registry-only, for CI: every
frame the GNC receives is encoded by MAVSDK and every frame it sends is decoded by MAVSDK, and MAVSDK's
own autopilot behaviour applies — its heartbeat (armed flag from its ``ActionServer``), its arming
handshake (``ActionServer`` answers MAV_CMD 400 itself), its silence on SET_MESSAGE_INTERVAL (511) unless
a ``MavlinkDirectServer`` command subscription answers it (``ack_message_interval``).

:class:`MavsdkLink` is the face :class:`~.emulator.VehicleEmulator` needs from a link (``recv``,
``pack``, ``send_raw``), so the board's rules stay the emulator's (:class:`borea_sim.board.FlightBoard`):

* in: every message MAVSDK decodes from the GNC (``subscribe_message("")``, filtered to the GNC's ids) is
  rebuilt as a pymavlink message object (a container only: the values are MAVSDK's) for the emulator;
  MAV_CMD 511 is dropped when the board does not answer it (it then streams at its own rates);
* out: what the emulator emits goes out through ``MavlinkDirectServer.send_message`` as JSON fields
  (MAVSDK encodes the frame); its HEARTBEAT is not sent (MAVSDK sends its own at 1 Hz, the armed flag
  mirrored with ``ActionServer.set_armed_state``) and neither is its ACK of MAV_CMD 400 (MAVSDK's
  ``ActionServer`` answered, with ``set_armable``/``set_disarmable`` kept equal to the board's rule,
  :func:`borea_sim.board.decide_arm`, before every step).

What MAVSDK cannot carry here: the fallback bit of the Borea heartbeat (``custom_mode`` bit 0; the
ACTUATOR_OUTPUT_STATUS bit 31 still tells it), signing (MAVSDK's C++ peers cannot sign MAVLink 2), fault
injection on the bytes (there are none on this side).
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import threading
from collections import deque
from collections.abc import Callable
from typing import Any

from .config import MavlinkConfig
from .dialect import MAV_CMD_COMPONENT_ARM_DISARM, MAV_CMD_SET_MESSAGE_INTERVAL
from .dialect import mavlink2 as m

__all__ = ["MavsdkLink", "MavsdkUnavailable", "mavsdk_url"]

log = logging.getLogger(__name__)

#: (armable, force_armable, disarmable, force_disarmable) from the board's rule
ArmFlags = tuple[bool, bool, bool, bool]


def _thread_ids() -> set[int]:
    """Native ids of this process's threads (Linux /proc; empty elsewhere)."""
    try:
        return {int(t) for t in os.listdir("/proc/self/task")}
    except OSError:
        return set()


class MavsdkUnavailable(RuntimeError):
    """MAVSDK is not installed or its C++ core cannot start here (one line)."""


def mavsdk_url(url: str) -> str:
    """A pymavlink-style URL (``udpout:HOST:PORT``, ``udpin:…``, ``tcp:…``) in MAVSDK's form
    (``udpout://HOST:PORT``); MAVSDK's own form passes unchanged."""
    if "://" in url:
        return url
    scheme, _, rest = url.partition(":")
    if scheme not in ("udpin", "udpout", "tcp", "tcpin", "udp"):
        raise ValueError(f"MAVSDK board: unsupported URL {url!r} (udpin:, udpout:, tcp:, tcpin:)")
    return f"{'udpin' if scheme == 'udp' else scheme}://{rest}"


def _from_json(name: str, fields_json: str) -> Any | None:
    """A pymavlink message object carrying the values MAVSDK decoded; None if unknown or malformed."""
    cls = getattr(m, f"MAVLink_{name.lower()}_message", None)
    if cls is None:
        return None
    try:
        f = json.loads(fields_json)
        return cls(*[f[n] for n in cls.fieldnames])
    except (ValueError, KeyError, TypeError):
        return None


class MavsdkLink:
    """MAVSDK in the autopilot role as the emulator's link (see the module docstring).

    Parameters
    ----------
    url : str
        Where the GNC is (``udpout:127.0.0.1:14540`` for a GNC on ``udpin``).
    cfg : MavlinkConfig
        ``vehicle`` (our ids) and ``gnc`` (whose frames we take).
    ack_message_interval : bool
        Answer SET_MESSAGE_INTERVAL (a ``MavlinkDirectServer`` command subscription; the emulator's
        answer goes out). False: MAVSDK's default, no answer at all.
    """

    def __init__(self, url: str, cfg: MavlinkConfig, ack_message_interval: bool = True) -> None:
        try:
            from mavsdk import Configuration, Mavsdk
            from mavsdk.component_type import ComponentType
            from mavsdk.plugins.action_server import ActionServer
            from mavsdk.plugins.mavlink_direct_server import MavlinkDirectServer, MavlinkMessage
        except Exception as exc:  # not installed, or its C++ core does not load on this machine
            raise MavsdkUnavailable(f"mavsdk cannot start: {type(exc).__name__}: {exc}") from None
        self._cfg = cfg
        self._gnc = (cfg.gnc.system_id, cfg.gnc.component_id)
        self._message = MavlinkMessage
        self.ack_message_interval = ack_message_interval
        before = _thread_ids()
        conf = Configuration.create_with_component_type(ComponentType.AUTOPILOT)
        conf.system_id = cfg.vehicle.system_id
        conf.component_id = cfg.vehicle.component_id
        self.sdk = Mavsdk(conf)
        result = self.sdk.add_any_connection(mavsdk_url(url))
        if int(result) != 0:
            self.sdk.destroy()
            raise MavsdkUnavailable(f"mavsdk cannot open {url}: {result!r}")
        server = self.sdk.server_component()
        self.direct = MavlinkDirectServer(server)
        self.action = ActionServer(server)
        #: native ids of MAVSDK's own threads (receive, send, timers): :meth:`share_scheduling` gives
        #: them the board thread's scheduling, since they carry the board's frames
        self.threads = sorted(_thread_ids() - before)
        self._lock = threading.Lock()
        self._rx: deque[Any] = deque()
        self._flags: ArmFlags | None = None
        self._armed: bool | None = None
        self.arm_rule: Callable[[], ArmFlags] | None = None
        self.counters = dict.fromkeys(("rx", "rx_foreign", "rx_undecodable", "tx", "tx_failed",
                                       "heartbeats_mirrored", "acks_by_mavsdk", "intervals_ignored"), 0)
        self._subs = [self.direct.subscribe_message("", self._on_message)]
        if ack_message_interval:   # while subscribed, MAVSDK leaves the answer to us (the emulator)
            self._subs.append(self.direct.subscribe_command(MAV_CMD_SET_MESSAGE_INTERVAL, lambda *_: None))
        self.set_arm_flags((False, False, True, True))

    # -- MAVSDK's threads ---------------------------------------------------------------------------
    def _on_message(self, msg: Any, _user: Any) -> None:
        if (int(msg.system_id), int(msg.component_id)) != self._gnc:
            self.counters["rx_foreign"] += 1
            return
        obj = _from_json(msg.message_name, msg.fields_json)
        if obj is None:
            self.counters["rx_undecodable"] += 1
            return
        with self._lock:
            self._rx.append(obj)

    # -- the emulator's side ------------------------------------------------------------------------
    def set_arm_flags(self, flags: ArmFlags) -> None:
        """What MAVSDK's ActionServer accepts (set only on a change: each is a call into C++)."""
        if flags != self._flags:
            self._flags = flags
            self.action.set_armable(flags[0], flags[1])
            self.action.set_disarmable(flags[2], flags[3])

    def recv(self, timeout_s: float = 0.0) -> list[Any]:
        """What MAVSDK decoded since the last call (never waits: the emulator paces itself)."""
        if self.arm_rule is not None:
            self.set_arm_flags(self.arm_rule())
        with self._lock:
            out, self._rx = list(self._rx), deque()
        self.counters["rx"] += len(out)
        if self.ack_message_interval:
            return out
        keep = [x for x in out if not (x.get_type() == "COMMAND_LONG"
                                       and int(x.command) == MAV_CMD_SET_MESSAGE_INTERVAL)]
        self.counters["intervals_ignored"] += len(out) - len(keep)
        return keep

    def pack(self, msg: Any) -> Any:
        """No bytes here: MAVSDK encodes (the emulator hands the message back to :meth:`send_raw`)."""
        return msg

    def send_raw(self, msg: Any) -> None:
        """Send one emulator message through MAVSDK (see the module docstring for what is not sent)."""
        kind = msg.get_type()
        if kind == "HEARTBEAT":                    # MAVSDK heartbeats itself: mirror the armed flag
            armed = bool(int(msg.base_mode) & m.MAV_MODE_FLAG_SAFETY_ARMED)
            if armed != self._armed:
                self._armed = armed
                self.action.set_armed_state(armed)
                self.counters["heartbeats_mirrored"] += 1
            return
        if kind == "COMMAND_ACK" and int(msg.command) == MAV_CMD_COMPONENT_ARM_DISARM:
            self.counters["acks_by_mavsdk"] += 1   # MAVSDK's ActionServer answered already
            return
        fields = msg.to_dict()
        fields.pop("mavpackettype", None)
        tgt_sys = int(fields.get("target_system", 0))
        tgt_comp = int(fields.get("target_component", 0))
        v = self._cfg.vehicle
        try:
            self.direct.send_message(self._message(kind, v.system_id, v.component_id, tgt_sys, tgt_comp,
                                                   json.dumps(fields)))
            self.counters["tx"] += 1
        except Exception as exc:                   # a refused message is counted, never fatal
            self.counters["tx_failed"] += 1
            log.debug("MAVSDK refused %s: %s", kind, exc)

    def share_scheduling(self) -> None:
        """Give MAVSDK's threads the calling thread's scheduling policy (the board is its own computer;
        beside the graph it must not starve: borea_ros.realtime ``for_vehicle``). Never raises."""
        with contextlib.suppress(OSError, AttributeError):
            policy, param = os.sched_getscheduler(0), os.sched_getparam(0)
            for tid in self.threads:
                with contextlib.suppress(OSError):
                    os.sched_setscheduler(tid, policy, param)

    def close(self) -> None:
        """Stop MAVSDK (its plugins and subscriptions go with it)."""
        self.sdk.destroy()
