"""PI C-887 hexapod controller over GCS 2 (TCP port 50000) with PI's ``pipython``, no Drake.

Commands used (PI *C-887 User Manual* / PIPython documentation, GCS 2): ``*IDN?``
(identity), ``FRF?`` (are the axes referenced), ``VLS`` (platform velocity, mm/s), ``MOV``
(absolute target; the controller refuses the whole command with error 7 when any target
is out of its limits), ``POS?``/``ONT?`` (position, on target), ``ERR?`` (read and clear
the error code), ``HLT`` (halt smoothly; sets error 10).

Units on the wire: X, Y, Z in mm, U, V, W in degrees; this module speaks SI (m, rad).

``pipython`` is reached through its socket gateway (``GCSDevice(gateway=PISocket(...))``)
so no PI shared library is needed. Its ``PISocket`` reads a non-blocking socket in a busy
loop, which holds a CPU core and the GIL while waiting for an answer; :class:`WaitingSocket`
waits in ``select`` instead (the GIL is released while the controller answers), which in
one process with the control loop cut a ``POS?`` + ``ONT?`` round trip from ~2.3 ms to
~0.3 ms on this project's 2-core machine.

A background thread sends a changed target (``MOV`` then ``ERR?``) and polls ``POS?`` and
``ONT?`` every ``poll_period_s`` (``ERR?`` about every 10 ms), latching the newest
values; the control loop never waits on the controller.

**One exchange per poll** (``pipelined``, the default): GCS 2 takes one command per line
(C-887 manual, "GCS Syntax": a command line ends with LF), so ``POS? ONT?`` cannot share
a line, but the controller executes the lines it receives in order and answers each
query in turn. Each poll therefore writes one TCP segment, ``[MOV X .. W ..\n]
[ERR?\n]POS? X Y Z U V W\nONT? X Y Z U V W\n``, and reads the answers together from
pipython's gateway socket (pipython itself waits for each answer before sending the
next line). That is one round trip instead of two to four, and it bypasses pipython's
per-query argument checks, logging and answer parsing, which were most of the ~0.3 ms
of Python per ``POS?``/``ONT?`` poll measured in the control loop's process
(benchmarks/RESULTS.md, "Hardware pacing"). ``pipelined=False`` polls with pipython's
``qPOS``/``qONT``/``MOV``/``qERR`` (the reference the tests compare it with).
"""
from __future__ import annotations

import select
import socket
import threading
import time
from dataclasses import dataclass

import numpy as np

AXES = ("X", "Y", "Z", "U", "V", "W")
DEFAULT_PORT = 50000
E_NONE = 0
E_OUT_OF_LIMITS = 7   # PI_CNTR_POS_OUT_OF_LIMITS: a MOV target outside the travel
E_STOPPED = 10        # PI_CNTR_STOP: after HLT / STP
_TO_GCS = np.array([1e3, 1e3, 1e3, *(3 * [180.0 / np.pi])])
"""SI (m, rad) -> GCS units (mm, deg), per axis."""
_AXES_ARG = " ".join(AXES)
_POLL = f"POS? {_AXES_ARG}\nONT? {_AXES_ARG}\n".encode("ascii")
_ERR = b"ERR?\n"
_PREFIX = tuple(f"{a}=".encode("ascii") for a in AXES)
_NL, _CONT = b"\n", b" \n"
ERROR_PERIOD_S = 0.01
"""ERR? about every 10 ms whatever the poll period (docs/assumptions.md A90)."""


class HardwareError(RuntimeError):
    """A device cannot be used (not reachable, not referenced, missing client library)."""


def _pipython():
    try:
        from pipython import GCSDevice, GCSError
        from pipython.pidevice.interfaces.pigateway import PI_CONTROLLER_CODEPAGE
        from pipython.pidevice.interfaces.pisocket import PISocket
    except ImportError:
        raise HardwareError("the hexapod driver needs PI's pipython: pip install -e '.[hardware]'") from None
    return GCSDevice, GCSError, PISocket, PI_CONTROLLER_CODEPAGE


def _waiting_socket_class():
    _, _, PISocket, codepage = _pipython()

    class WaitingSocket(PISocket):
        """pipython's socket gateway, reading with ``select`` instead of spinning."""

        def read(self):
            try:
                ready, _, _ = select.select([self._socket], [], [], 0.01)
                if not ready:
                    return ""
                data = self._socket.recv(2048)
            except (OSError, ValueError):
                return ""
            if not data:  # the controller closed the connection
                self._peer_closed = True
                return ""
            return data.decode(encoding=codepage, errors="ignore")

        def close(self):
            if self._connected:
                try:
                    super().close()
                except OSError:
                    self._connected = False

    return WaitingSocket


@dataclass(frozen=True)
class Reading:
    """The latest latched controller state (SI units)."""

    pose: np.ndarray        # x, y, z (m), u, v, w (rad)
    on_target: bool
    error: int              # last nonzero ERR? since the last accepted MOV, else 0
    connected: bool
    fault: str              # why the link is down, "" while up
    polls: int
    received_at: float      # monotonic s of the newest POS?


class GcsHexapodClient:
    """Connects, checks identity and referencing, then polls in a thread (module docstring).

    Args:
        host, port: the C-887 (port 50000).
        poll_period_s: s, target period of the POS?/ONT? polling (docs/assumptions.md A157).
        timeout_s: s, a query not answered within it takes the link down.
        error_every: poll ``ERR?`` every this many polls; default: every ``ERROR_PERIOD_S``.
        pipelined: one exchange per poll (module docstring); False: pipython's queries.
    """

    def __init__(self, host: str, port: int = DEFAULT_PORT, poll_period_s: float = 5e-3,
                 timeout_s: float = 0.25, error_every: int | None = None, pipelined: bool = True):
        GCSDevice, self._GCSError, _, _ = _pipython()
        self.host, self.port = host, int(port)
        self._period = float(poll_period_s)
        if error_every is None:
            error_every = round(ERROR_PERIOD_S / self._period)
        self._error_every = max(1, int(error_every))
        self.pipelined = bool(pipelined)
        self._timeout = float(timeout_s)
        self._buf = bytearray(8192)  # one poll's answers (~200 bytes), reused
        try:
            self._gateway = _waiting_socket_class()(host, self.port)
        except OSError as e:
            raise HardwareError(f"hexapod: cannot connect to {host}:{port}: {e}") from None
        self._gateway.settimeout(int(timeout_s * 1000))
        self._dev = GCSDevice(gateway=self._gateway)
        self._dev.errcheck = False  # ERR? is polled explicitly (errcheck would send it after every command)
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = None
        try:
            self.identity = self._dev.qIDN().strip()
            axes = list(self._dev.qSAI())
            missing = [a for a in AXES if a not in axes]
            if missing:
                raise HardwareError(f"hexapod at {host}:{port} has no axes {missing} (SAI? = {axes})")
            self.referenced = {a: bool(v) for a, v in self._dev.qFRF(list(AXES)).items()}
            self._dev.qERR()  # clear an old error
            pose = self._query_pose()
        except self._GCSError as e:
            self.close()
            raise HardwareError(f"hexapod at {host}:{port}: {e}") from None
        self._pending = None
        self._sent = None
        self._latest = Reading(pose, True, E_NONE, True, "", 0, time.monotonic())

    # -- queries in the caller's thread (before start) --------------------------------
    def _query_pose(self) -> np.ndarray:
        pos = self._dev.qPOS(list(AXES))
        return np.array([pos[a] for a in AXES]) / _TO_GCS

    @property
    def all_referenced(self) -> bool:
        return all(self.referenced.values())

    def set_velocity(self, velocity_m_per_s: float) -> None:
        """VLS: the platform velocity (thesis §6.1.1: the hexapod's controller keeps it)."""
        with self._lock:
            self._dev.VLS(float(velocity_m_per_s) * 1e3)

    # -- the polling thread -----------------------------------------------------------
    def start(self, first_poll_timeout_s: float = 1.0) -> bool:
        """Start polling; True once the first POS?/ONT? answer is latched."""
        if self._thread is None:
            self._stop.clear()
            self._thread = threading.Thread(target=self._loop, name=f"gcs-{self.host}:{self.port}", daemon=True)
            self._thread.start()
        end = time.monotonic() + first_poll_timeout_s
        while self._latest.polls == 0 and self._latest.connected and time.monotonic() < end:
            time.sleep(0.0005)
        return self._latest.polls > 0

    def command(self, pose) -> None:
        """Latch a new target (m, rad); the thread sends it with MOV."""
        self._pending = np.array(pose, dtype=float)

    def latest(self) -> Reading:
        return self._latest

    @property
    def poll_rate_hz(self) -> float:
        """Measured POS?/ONT? polls per second since the first."""
        r = self._latest
        t0 = getattr(self, "_t_first_poll", None)
        return (r.polls - 1) / (r.received_at - t0) if t0 is not None and r.received_at > t0 else 0.0

    def _exchange(self, mov, want_err):
        """One pipelined poll (module docstring): returns (ERR? or None, pose in GCS
        units, all on target). Raises OSError on a closed link, a timeout or an answer
        that is not the one asked for."""
        sock = self._gateway._socket
        sock.sendall((mov or b"") + (_ERR if want_err else b"") + _POLL)
        expected = 3 if want_err else 2
        buf, n = self._buf, 0
        view = memoryview(buf)
        end = time.monotonic() + self._timeout
        while True:
            ready, _, _ = select.select([sock], [], [], max(0.0, end - time.monotonic()))
            if not ready:
                raise OSError(f"no answer to POS?/ONT? within {self._timeout * 1e3:g} ms")
            got = sock.recv_into(view[n:])
            if not got:
                raise OSError("the controller closed the connection")
            n += got
            data = bytes(view[:n])
            # an answer ends with a line that is not continued by SP LF (GCS 2 multi-line)
            if data.endswith(_NL) and data.count(_NL) - data.count(_CONT) >= expected:
                break
            if n == len(buf):
                raise OSError("answer to POS?/ONT? too long")
        lines = data.split(_NL)
        i, err = 0, None
        if want_err:
            err, i = int(lines[0]), 1
        pose, on = [0.0] * 6, True
        for k in range(6):
            p, o = lines[i + k], lines[i + 6 + k]
            pre = _PREFIX[k]
            if not (p.startswith(pre) and o.startswith(pre)):
                raise OSError(f"unexpected answer to POS?/ONT?: {p[:20]!r} / {o[:20]!r}")
            pose[k] = float(p[len(pre):])
            on = on and int(o[len(pre):]) == 1
        return err, pose, on

    def _poll_pipelined(self, polls, error):
        pending = self._pending
        mov = None
        if pending is not None and (self._sent is None or not np.array_equal(pending, self._sent)):
            g = pending * _TO_GCS
            mov = ("MOV " + " ".join(f"{a} {v:.7f}" for a, v in zip(AXES, g)) + "\n").encode("ascii")
            self._sent = pending
        want_err = mov is not None or polls % self._error_every == 0
        with self._lock:
            err, pose, on = self._exchange(mov, want_err)
        if mov is not None:
            error = err  # 7: refused as out of limits (ERR? right after the MOV)
        elif err:
            error = err
        return pose, on, error

    def _poll_pipython(self, polls, error):
        dev = self._dev
        with self._lock:
            pending = self._pending
            if pending is not None and (self._sent is None or not np.array_equal(pending, self._sent)):
                g = pending * _TO_GCS
                dev.MOV(list(AXES), [float(v) for v in g])
                self._sent = pending
                error = dev.qERR()  # 7: refused as out of limits
            pos = dev.qPOS(list(AXES))
            ont = dev.qONT(list(AXES))
            if polls % self._error_every == 0:
                e = dev.qERR()
                if e:
                    error = e
        if getattr(self._gateway, "_peer_closed", False):
            raise OSError("the controller closed the connection")
        return [pos[a] for a in AXES], all(ont.values()), error

    def _loop(self):
        GCSError = self._GCSError
        poll = self._poll_pipelined if self.pipelined else self._poll_pipython
        polls, error = 0, E_NONE
        next_t = time.monotonic()
        while not self._stop.is_set():
            try:
                pose, on, error = poll(polls, error)
            except (GCSError, OSError, ValueError) as e:
                r = self._latest
                self._latest = Reading(r.pose, False, r.error, False, f"{type(e).__name__}: {e}",
                                       polls, r.received_at)
                return
            polls += 1
            now = time.monotonic()
            if polls == 1:
                self._t_first_poll = now
            pose_si = np.array(pose)
            pose_si /= _TO_GCS
            self._latest = Reading(pose_si, on, error, True, "", polls, now)  # one reference swap
            next_t += self._period
            wait = next_t - time.monotonic()
            if wait > 0:
                self._stop.wait(wait)
            else:
                next_t = time.monotonic()  # behind: poll again at once, never in bursts

    def halt(self) -> bool:
        """HLT: stop the platform smoothly (error 10 expected afterwards). With the link
        down, HLT goes over a fresh connection (a rebooted controller or a re-plugged
        cable answers again); False if the controller could not be reached at all."""
        self._pending = self._sent = None
        if self._latest.connected:
            try:
                if self._lock.acquire(timeout=1.0):
                    try:
                        self._dev.HLT(noraise=True)
                        return True
                    finally:
                        self._lock.release()
            except (self._GCSError, OSError):
                pass
        try:
            with socket.create_connection((self.host, self.port), timeout=0.5) as s:
                s.sendall(b"HLT\n")
            return True
        except OSError:
            return False

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None

    def close(self) -> None:
        self.stop()
        try:
            self._dev.__exit__(None, None, None)  # unregisters pipython's callback, closes the socket
        except OSError:
            pass
