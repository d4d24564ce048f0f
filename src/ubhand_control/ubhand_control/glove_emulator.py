"""``glove_emulator [--calibration FILE] [--cycle S] [--unplugged]``: a CyberGlove-style
glove on a pseudo-terminal, the device file a real glove's USB-serial adapter would be.

It prints the device path (``/dev/pts/N``) and answers the glove node's requests until
Ctrl-C: a hand that closes and opens every ``--cycle`` seconds (of records: one per 4 ms
request), on the sensors the calibration maps to flexion joints. Start the glove node
on it in place of ``/dev/ttyUSB0``::

    .venv/bin/glove_emulator &
    .venv/bin/glove --ros-args -p calibration_file:=config/glove_calibration.yaml -p port:=/dev/pts/N
"""
from __future__ import annotations

import argparse
import os
import select
import signal
import sys
import threading

from ubhand_description.core.validation import ConfigError

from .core.glove import load_calibration
from .core.glove_emulator import GloveEmulator


def emulator_for(calibration, cycle: float = 2.0, unplugged: bool = False) -> GloveEmulator:
    """An emulator whose records close every calibrated joint but the rotations."""
    flexion = [j.sensor for j in calibration.joints if not j.name.endswith("rotation")]
    return GloveEmulator(calibration.sensors, flexion, cycle=cycle, unplugged=unplugged)


def serve_pty(emulator: GloveEmulator) -> tuple[str, threading.Event, threading.Thread]:
    """Serve ``emulator`` on a new pseudo-terminal (raw mode) in a daemon thread.

    Returns the device path to open as the glove's port, an event that stops the thread
    when set, and the thread (join it after setting the event; it closes the pty).
    """
    import tty

    master, slave = os.openpty()
    tty.setraw(slave)
    path = os.ttyname(slave)
    stop = threading.Event()

    def run():
        try:
            while not stop.is_set():
                ready, _, _ = select.select([master], [], [], 0.05)
                if not ready:
                    continue
                try:
                    received = os.read(master, 4096)
                except OSError:              # no reader on the other side yet
                    continue
                reply = emulator.answer(received)
                if reply:
                    os.write(master, reply)
        finally:
            os.close(master)
            os.close(slave)

    thread = threading.Thread(target=run, name="glove-emulator", daemon=True)
    thread.start()
    return path, stop, thread


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="glove_emulator",
                                     description=__doc__.split("\n\n")[0].split(": ", 1)[1])
    parser.add_argument("--calibration", default="config/glove_calibration.yaml",
                        help="the calibration whose sensors the records fill")
    parser.add_argument("--cycle", type=float, default=2.0,
                        help="seconds of records per close-and-open (default 2)")
    parser.add_argument("--unplugged", action="store_true",
                        help="answer every request with the error 'glove not plugged in'")
    args = parser.parse_args(argv)
    try:
        calibration = load_calibration(args.calibration)
    except ConfigError as error:
        print(f"glove_emulator: {error}", file=sys.stderr)
        return 2
    if not args.cycle > 0:
        print(f"glove_emulator: --cycle must be > 0 s, got {args.cycle}", file=sys.stderr)
        return 2
    path, stop, thread = serve_pty(emulator_for(calibration, args.cycle, args.unplugged))
    print(path, flush=True)
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        while thread.is_alive() and not stop.wait(0.5):
            pass
    except KeyboardInterrupt:
        pass
    stop.set()
    thread.join()
    return 0


if __name__ == "__main__":
    sys.exit(main())
