"""A :class:`hafc.VirtualDrive` on a python-can bus, so that any CANopen
master (python-canopen's ``BaseNode402``, a PLC's stack on a virtual
interface) drives it: every frame the bus carries goes to the drive, every
frame the drive answers goes back on the bus, and the heartbeat runs on the
bus's clock (``pip install python-can``; ``canopen`` for a master)."""

from __future__ import annotations

import os
import tempfile
import threading
import time
from typing import Any, Optional

from ._hafc import VirtualDrive

__all__ = ["DriveOnBus", "attach", "eds_path", "wait_for"]


class DriveOnBus:
    """A drive attached to a bus; ``close()`` (or leaving a ``with`` block)
    detaches it."""

    def __init__(self, drive: VirtualDrive, bus: Any, heartbeat_ms: int = 10,
                 owns_bus: bool = False) -> None:
        import can

        self.drive = drive
        self.bus = bus
        self._owns_bus = owns_bus
        self._can = can
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._send(drive.boot())
        self._rx = threading.Thread(target=self._receive, daemon=True)
        self._hb = threading.Thread(target=self._beat, args=(heartbeat_ms,), daemon=True)
        self._rx.start()
        self._hb.start()

    def _send(self, frames: Any) -> None:
        for cob_id, data in frames:
            self.bus.send(self._can.Message(arbitration_id=cob_id, data=data, is_extended_id=False))

    def _receive(self) -> None:
        while not self._stop.is_set():
            msg = self.bus.recv(timeout=0.05)
            if msg is None or msg.is_extended_id or msg.is_remote_frame:
                continue
            with self._lock:
                frames = self.drive.receive(msg.arbitration_id, bytes(msg.data))
            self._send(frames)

    def _beat(self, period_ms: int) -> None:
        while not self._stop.wait(period_ms / 1000.0):
            with self._lock:
                frames = self.drive.tick(period_ms)
            self._send(frames)

    def close(self) -> None:
        """Detaches the drive (its threads end); a bus that :func:`attach`
        opened is shut down, one it was given stays open."""
        self._stop.set()
        self._rx.join()
        self._hb.join()
        if self._owns_bus:
            self.bus.shutdown()

    def __enter__(self) -> "DriveOnBus":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def attach(drive: VirtualDrive, bus: Optional[Any] = None, channel: str = "hafc",
           heartbeat_ms: int = 10) -> DriveOnBus:
    """Puts ``drive`` on ``bus`` (default: python-can's virtual interface on
    ``channel``, which a master joins with
    ``canopen.Network().connect(interface="virtual", channel=channel)``)."""
    if bus is None:
        import can

        bus = can.Bus(interface="virtual", channel=channel, receive_own_messages=False)
        return DriveOnBus(drive, bus, heartbeat_ms, owns_bus=True)
    return DriveOnBus(drive, bus, heartbeat_ms)


def wait_for(predicate: Any, timeout: float = 2.0) -> bool:
    """Polls ``predicate`` until it is true or ``timeout`` seconds passed."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.002)
    return bool(predicate())


def eds_path(directory: Optional[str] = None) -> str:
    """Writes the drive's electronic data sheet (:meth:`VirtualDrive.eds`)
    to ``hafc-drive.eds`` in ``directory`` (default: a temporary directory)
    and returns its path, for a master that loads a file
    (``canopen.BaseNode402(node_id, eds_path())``)."""
    directory = directory or tempfile.mkdtemp(prefix="hafc-eds-")
    path = os.path.join(directory, "hafc-drive.eds")
    with open(path + ".part", "w", encoding="utf-8") as f:
        f.write(VirtualDrive.eds())
    os.replace(path + ".part", path)
    return path
