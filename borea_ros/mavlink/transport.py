"""Byte transports under the MAVLink link: UDP in/out, TCP client/server, serial (termios).

Each transport moves raw bytes only; framing, CRC, signing and filtering live in :mod:`.link`. All
sockets are non-blocking after :meth:`Transport.open`; only ``open`` may block, bounded by its
``timeout_s``. No transport prints or retries forever (unlike pymavlink's ``mavutil`` classes, which
print and sleep in their reconnect loops); failures are counted by the link.

``read()`` returns a list of ``(data, source, rx_ns)`` chunks: for UDP one chunk per datagram (the link
parses each datagram with its own framer state) with its kernel receive time (``SO_TIMESTAMPNS``), so
the link can shed datagrams that waited too long; for streams whatever bytes have arrived (``source``
and ``rx_ns`` None).
"""

from __future__ import annotations

import errno
import logging
import os
import select
import socket
import struct
import termios
import time
import tty
from typing import Protocol

from .url import Endpoint

__all__ = ["Address", "Chunk", "LinkOpenError", "Transport", "make_transport", "wait_readable"]

log = logging.getLogger(__name__)

_UDP_MAX = 65535      # largest UDP payload
#: UDP receive buffer asked for (SO_RCVBUFFORCE as root, else SO_RCVBUF capped by net.core.rmem_max):
#: 4 MiB hold ~3 s of a 1.2 MB/s junk flood, so a bridge descheduled for a moment on a busy companion
#: computer loses no IMU frame to a full buffer (the 212 KiB Linux default holds 0.17 s of it).
UDP_RCVBUF_BYTES = 4 << 20
_SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35)   # Linux asm-generic value (also SCM_TIMESTAMPNS)
_TIMESPEC = struct.Struct("qq")
_STREAM_CHUNK = 65536  # bytes per stream read() call
_READ_BURST = 16      # datagrams / reads per read() call (the link checks its byte budget between calls)
_RETRYABLE = (errno.EAGAIN, errno.EWOULDBLOCK, errno.EINTR)
_TX_STALL_S = 0.05    # longest a write may wait on a full kernel buffer (then the frame is dropped)
_TX_POLL_S = 0.005    # select() granularity while waiting on a full buffer

Address = tuple[str, int]
#: One read: (bytes, source address or None, kernel receive time in ns since the epoch or None).
Chunk = tuple[bytes, "Address | None", "int | None"]


class LinkOpenError(OSError):
    """The connection could not be opened (one-line message naming the URL)."""


class Transport(Protocol):
    """What :class:`~borea_ros.mavlink.link.MavLink` needs from a byte transport."""

    datagram: bool

    def open(self, timeout_s: float) -> None: ...
    def filenos(self) -> list[int]: ...
    def read(self) -> list[Chunk]: ...
    def write(self, data: bytes) -> bool: ...
    def note_peer(self, source: Address | None) -> None: ...
    def reconnected(self) -> bool: ...
    def close(self) -> None: ...
    def local_address(self) -> Address | None: ...


def wait_readable(filenos: list[int], timeout_s: float) -> bool:
    """Block up to ``timeout_s`` until one of ``filenos`` is readable."""
    fds = [f for f in filenos if f >= 0]
    if not fds:
        if timeout_s > 0:
            time.sleep(timeout_s)
        return False
    try:
        r, _, _ = select.select(fds, [], [], max(0.0, timeout_s))
    except (OSError, ValueError):
        return False
    return bool(r)


class _Udp:
    """Shared non-blocking UDP socket handling of :class:`UdpIn` and :class:`UdpOut`."""

    datagram = True

    def __init__(self, ep: Endpoint) -> None:
        self._ep = ep
        self._sock: socket.socket | None = None

    def _open(self, attach: str, what: str) -> None:
        """Create the socket and ``bind`` or ``connect`` it (``attach``); ``what`` names it in errors."""
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            getattr(s, attach)((self._ep.host, self._ep.port))
        except OSError as exc:
            s.close()
            raise LinkOpenError(f"{self._ep}: cannot {what} ({exc.strerror or exc})") from None
        for opt in (getattr(socket, "SO_RCVBUFFORCE", None), socket.SO_RCVBUF):
            if opt is None:
                continue
            try:
                s.setsockopt(socket.SOL_SOCKET, opt, UDP_RCVBUF_BYTES)
                break
            except OSError:  # not root (FORCE) or no such option: the next, or the default
                continue
        try:
            s.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
            self._stamped = True
        except OSError:
            self._stamped = False
        s.setblocking(False)
        self._sock = s

    def _recv_stamped(self, sock: socket.socket) -> Chunk:
        """One datagram with its source and kernel receive time."""
        if not getattr(self, "_stamped", False):
            data, addr = sock.recvfrom(_UDP_MAX)
            return data, addr, None
        data, anc, _flags, addr = sock.recvmsg(_UDP_MAX, 64)
        rx_ns = None
        for level, kind, payload in anc:
            if level == socket.SOL_SOCKET and kind == _SO_TIMESTAMPNS and len(payload) >= _TIMESPEC.size:
                sec, nsec = _TIMESPEC.unpack_from(payload)
                rx_ns = sec * 1_000_000_000 + nsec
        return data, addr, rx_ns

    def _recv(self, sock: socket.socket) -> Chunk:
        raise NotImplementedError

    def _recv_error(self, exc: OSError) -> bool:
        """True to keep reading after ``exc``, False to stop this burst."""
        return False

    def filenos(self) -> list[int]:
        return [self._sock.fileno()] if self._sock is not None else []

    def reconnected(self) -> bool:
        return False

    def read(self) -> list[Chunk]:
        """Up to a burst of datagrams, each with its source (None where the kernel filters the peer)."""
        out: list[Chunk] = []
        if self._sock is None:
            return out
        for _ in range(_READ_BURST):
            try:
                out.append(self._recv(self._sock))
            except OSError as exc:
                if not self._recv_error(exc):
                    break
        return out

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None

    def local_address(self) -> Address | None:
        return self._sock.getsockname() if self._sock is not None else None


class UdpIn(_Udp):
    """``udpin:HOST:PORT``: bound socket; replies go to the one peer the link pinned (``note_peer``)."""

    def __init__(self, ep: Endpoint) -> None:
        super().__init__(ep)
        self.peer: Address | None = None

    def open(self, timeout_s: float) -> None:
        self._open("bind", "bind")

    def _recv(self, sock: socket.socket) -> Chunk:
        return self._recv_stamped(sock)

    def _recv_error(self, exc: OSError) -> bool:
        if exc.errno not in _RETRYABLE and exc.errno != errno.ECONNREFUSED:
            log.debug("udpin recv error: %s", exc)
        return False

    def note_peer(self, source: Address | None) -> None:
        if source is not None:
            self.peer = source

    def write(self, data: bytes) -> bool:
        if self._sock is None or self.peer is None:
            return False
        try:
            self._sock.sendto(data, self.peer)
            return True
        except OSError as exc:
            log.debug("udpin send to %s failed: %s", self.peer, exc)
            return False


class UdpOut(_Udp):
    """``udpout:HOST:PORT``: connected UDP socket (the kernel filters replies to that peer)."""

    def open(self, timeout_s: float) -> None:
        self._open("connect", "resolve/connect")

    def _recv(self, sock: socket.socket) -> Chunk:
        data, _addr, rx_ns = self._recv_stamped(sock)
        return data, None, rx_ns

    def _recv_error(self, exc: OSError) -> bool:
        return exc.errno == errno.ECONNREFUSED  # ICMP port unreachable from an earlier send: read on

    def note_peer(self, source: Address | None) -> None:
        return None

    def write(self, data: bytes) -> bool:
        if self._sock is None:
            return False
        try:
            self._sock.send(data)
            return True
        except OSError:
            return False


class _Stream:
    """Shared non-blocking stream I/O for TCP sockets."""

    datagram = False
    _sock: socket.socket | None

    def _read_sock(self) -> tuple[list[Chunk], bool]:
        """Drain the socket; returns (chunks, eof)."""
        out: list[Chunk] = []
        if self._sock is None:
            return out, False
        for _ in range(_READ_BURST):
            try:
                data = self._sock.recv(_STREAM_CHUNK)
            except OSError as exc:
                if exc.errno in _RETRYABLE:
                    return out, False
                return out, True
            if not data:
                return out, True
            out.append((data, None, None))
        return out, False

    def _write_sock(self, data: bytes) -> bool:
        if self._sock is None:
            return False
        try:
            self._send_nb(data)
            return True
        except OSError:
            return False

    def _send_nb(self, data: bytes) -> None:
        assert self._sock is not None
        view = memoryview(data)
        deadline = time.monotonic() + _TX_STALL_S
        while view:
            try:
                n = self._sock.send(view)
                view = view[n:]
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise
                select.select([], [self._sock], [], _TX_POLL_S)

    def note_peer(self, source: Address | None) -> None:
        return None

    def reconnected(self) -> bool:
        """True once after the stream was replaced (the framer must drop a partial frame)."""
        flag, self._new_stream = getattr(self, "_new_stream", False), False
        return flag


class TcpClient(_Stream):
    """``tcp:HOST:PORT``: TCP client; reconnects lazily (non-blocking) after EOF/reset."""

    def __init__(self, ep: Endpoint, reconnect_period_s: float) -> None:
        self._ep = ep
        self._reconnect_period_s = reconnect_period_s
        self._sock: socket.socket | None = None
        self._pending: socket.socket | None = None
        self._last_attempt = 0.0
        self.disconnects = 0

    def open(self, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        last: OSError | None = None
        while True:
            try:
                s = socket.create_connection((self._ep.host, self._ep.port),
                                             timeout=max(_TX_POLL_S, deadline - time.monotonic()))
                break
            except OSError as exc:
                last = exc
                if time.monotonic() >= deadline:
                    reason = last.strerror or str(last)
                    raise LinkOpenError(f"{self._ep}: cannot connect ({reason})") from None
                time.sleep(min(_TX_STALL_S, max(0.0, deadline - time.monotonic())))
        self._setup(s)

    def _setup(self, s: socket.socket) -> None:
        s.setblocking(False)
        s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._sock = s
        self._new_stream = True

    def _try_reconnect(self) -> None:
        now = time.monotonic()
        if self._pending is not None:
            _, w, _ = select.select([], [self._pending], [], 0)
            if w:
                err = self._pending.getsockopt(socket.SOL_SOCKET, socket.SO_ERROR)
                s, self._pending = self._pending, None
                if err == 0:
                    self._setup(s)
                else:
                    s.close()
            return
        if now - self._last_attempt < self._reconnect_period_s:
            return
        self._last_attempt = now
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        s.setblocking(False)
        err = s.connect_ex((self._ep.host, self._ep.port))
        if err in (0, errno.EINPROGRESS):
            self._pending = s
        else:
            s.close()

    def filenos(self) -> list[int]:
        return [self._sock.fileno()] if self._sock is not None else []

    def read(self) -> list[Chunk]:
        if self._sock is None:
            self._try_reconnect()
            return []
        chunks, eof = self._read_sock()
        if eof:
            self._drop()
        return chunks

    def _drop(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None
            self.disconnects += 1
            self._last_attempt = time.monotonic()

    def write(self, data: bytes) -> bool:
        if self._sock is None:
            self._try_reconnect()
            return False
        ok = self._write_sock(data)
        if not ok:
            self._drop()
        return ok

    def close(self) -> None:
        for s in (self._sock, self._pending):
            if s is not None:
                s.close()
        self._sock = self._pending = None

    def local_address(self) -> Address | None:
        return self._sock.getsockname() if self._sock is not None else None


class TcpServer(_Stream):
    """``tcpin:HOST:PORT``: listens; one client at a time (a new connection replaces the old one)."""

    def __init__(self, ep: Endpoint) -> None:
        self._ep = ep
        self._listen: socket.socket | None = None
        self._sock: socket.socket | None = None
        self.disconnects = 0

    def open(self, timeout_s: float) -> None:
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((self._ep.host, self._ep.port))
            s.listen(1)
        except OSError as exc:
            s.close()
            raise LinkOpenError(f"{self._ep}: cannot listen ({exc.strerror})") from None
        s.setblocking(False)
        self._listen = s

    def _accept(self) -> None:
        if self._listen is None:
            return
        try:
            c, _ = self._listen.accept()
        except OSError:
            return
        if self._sock is not None:
            self._sock.close()
        c.setblocking(False)
        c.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._sock = c
        self._new_stream = True

    def filenos(self) -> list[int]:
        fds = [self._listen.fileno()] if self._listen is not None else []
        if self._sock is not None:
            fds.append(self._sock.fileno())
        return fds

    def read(self) -> list[Chunk]:
        self._accept()
        chunks, eof = self._read_sock()
        if eof and self._sock is not None:
            self._sock.close()
            self._sock = None
            self.disconnects += 1
        return chunks

    def write(self, data: bytes) -> bool:
        if self._sock is None:
            self._accept()
        return self._write_sock(data)

    def close(self) -> None:
        for s in (self._sock, self._listen):
            if s is not None:
                s.close()
        self._sock = self._listen = None

    def local_address(self) -> Address | None:
        return self._listen.getsockname() if self._listen is not None else None


_UNPLUGGED = (errno.EIO, errno.ENXIO, errno.ENODEV, errno.EBADF, errno.ENOENT)


class SerialPort:
    """``/dev/DEVICE,BAUD``: raw 8N1 termios serial port (works on a pty slave too).

    An unplugged device (USB adapter pulled, pty master closed: reads or writes fail with EIO/ENXIO/
    ENODEV, or the port hangs up) is closed and reopened under the same path at most every
    ``reconnect_period_s``, without blocking; ``disconnects`` counts the losses.
    """

    datagram = False

    def __init__(self, ep: Endpoint, reconnect_period_s: float = 1.0) -> None:
        self._ep = ep
        speed = getattr(termios, f"B{ep.baud}", None)
        if speed is None:
            raise ValueError(f"bad MAVLink URL '{ep}': unsupported baud rate {ep.baud}")
        self._speed = speed
        self._fd = -1
        self._reconnect_period_s = reconnect_period_s
        self._last_attempt = 0.0
        self._opened_once = False
        self._new_stream = False
        self.disconnects = 0

    def _open_fd(self) -> int:
        try:
            fd = os.open(self._ep.device, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        except OSError as exc:
            raise LinkOpenError(f"{self._ep}: cannot open serial device ({exc.strerror})") from None
        try:
            tty.setraw(fd)
            attrs = termios.tcgetattr(fd)
            attrs[2] |= termios.CLOCAL | termios.CREAD
            attrs[4] = attrs[5] = self._speed
            termios.tcsetattr(fd, termios.TCSANOW, attrs)
        except termios.error as exc:
            os.close(fd)
            raise LinkOpenError(f"{self._ep}: not a serial device ({exc.args[-1]})") from None
        return fd

    def open(self, timeout_s: float) -> None:
        self._fd = self._open_fd()
        self._opened_once = True

    def _unplugged(self, exc: OSError) -> None:
        log.warning("%s: serial device lost (%s); reopening every %g s", self._ep, exc.strerror or exc,
                    self._reconnect_period_s)
        self._drop()

    def _drop(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1
            self.disconnects += 1
            self._last_attempt = time.monotonic()

    def _try_reopen(self) -> None:
        now = time.monotonic()
        if not self._opened_once or now - self._last_attempt < self._reconnect_period_s:
            return
        self._last_attempt = now
        try:
            self._fd = self._open_fd()
        except LinkOpenError:
            return
        self._new_stream = True
        log.warning("%s: serial device back", self._ep)

    def filenos(self) -> list[int]:
        return [self._fd] if self._fd >= 0 else []

    def reconnected(self) -> bool:
        flag, self._new_stream = self._new_stream, False
        return flag

    def read(self) -> list[Chunk]:
        out: list[Chunk] = []
        if self._fd < 0:
            self._try_reopen()
            return out
        for _ in range(_READ_BURST):
            try:
                data = os.read(self._fd, _STREAM_CHUNK)
            except BlockingIOError:
                break
            except OSError as exc:
                if exc.errno in _UNPLUGGED:
                    self._unplugged(exc)
                break
            if not data:  # end of file: the other end hung up (a pty master closed)
                self._unplugged(OSError(errno.EIO, "hang-up"))
                break
            out.append((data, None, None))
        return out

    def note_peer(self, source: Address | None) -> None:
        return None

    def write(self, data: bytes) -> bool:
        if self._fd < 0:
            self._try_reopen()
            return False
        view = memoryview(data)
        deadline = time.monotonic() + _TX_STALL_S
        while view:
            try:
                view = view[os.write(self._fd, view):]
            except BlockingIOError:
                if time.monotonic() > deadline:
                    return False
                select.select([], [self._fd], [], _TX_POLL_S)
            except OSError as exc:
                if exc.errno in _UNPLUGGED:
                    self._unplugged(exc)
                return False
        return True

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1
        self._opened_once = False

    def local_address(self) -> Address | None:
        return None


def make_transport(ep: Endpoint, *, reconnect_period_s: float) -> Transport:
    """The transport for a parsed endpoint (nothing is opened yet)."""
    if ep.kind == "udpin":
        return UdpIn(ep)
    if ep.kind == "udpout":
        return UdpOut(ep)
    if ep.kind == "tcp":
        return TcpClient(ep, reconnect_period_s)
    if ep.kind == "tcpin":
        return TcpServer(ep)
    return SerialPort(ep, reconnect_period_s)
