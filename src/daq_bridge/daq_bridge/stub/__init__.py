"""A user-space stand-in for comedilib whose board is a simulated plant (the thesis's
virtual COMEDI board of chapter 7): build it with the system's C compiler, point the
bridge's ``comedi_library`` at it, and back its board with a
:class:`tendon_sim.core.virtual_board.VirtualBoard` in the same process. It lets the
``comedi`` backend's real binding code run without hardware (tests, ``dlr_demo
--board comedi-stub``)."""
import ctypes
import shutil
import subprocess
from pathlib import Path

import numpy as np

SOURCE = Path(__file__).resolve().parent / "comedi_stub.c"
COMPILER = shutil.which("cc") or shutil.which("gcc")
STEP = ctypes.CFUNCTYPE(None)


def build(directory: Path) -> Path:
    """Compile the stub into ``directory``/libcomedi_stub.so (needs ``cc``)."""
    if COMPILER is None:
        raise RuntimeError("no C compiler (cc or gcc) on the PATH to build the comedilib "
                           "stand-in; install one (Debian: apt-get install gcc)")
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    library = directory / "libcomedi_stub.so"
    subprocess.run([COMPILER, "-shared", "-fPIC", "-O2", "-Wall", "-Werror", "-o", str(library),
                    str(SOURCE), "-lm"], check=True, capture_output=True, text=True)
    return library


class Stub:
    """ctypes handle on the stub's configuration functions and code arrays."""

    def __init__(self, path: Path):
        self.path = str(path)
        self.lib = ctypes.CDLL(self.path)
        self.ai = (ctypes.c_uint * 16).in_dll(self.lib, "stub_ai")
        self.ao = (ctypes.c_uint * 4).in_dll(self.lib, "stub_ao")
        self.counter = (ctypes.c_uint * 6).in_dll(self.lib, "stub_counter")
        self.dio = (ctypes.c_uint * 48).in_dll(self.lib, "stub_dio")
        self.lib.stub_set_board_name.argtypes = [ctypes.c_char_p]
        self._callback = None
        self.lib.stub_reset()

    def attach(self, board) -> None:
        """Back the stub's board with a VirtualBoard: each sample read steps the plant
        with the DAC codes written so far and refreshes the ADC and counter codes."""
        mux = board.channel_map.multiplexer

        def address(lines) -> int:
            return sum((self.dio[line] & 1) << bit for bit, line in enumerate(lines))

        def step():
            selects = (0, 0) if mux is None else (address(mux.select_lines),
                                                  address(mux.input_select_lines))
            board.write(np.array(self.ao[:], dtype=np.int64), *selects)
            board.step()
            codes = board.read()
            n_adc = board.channel_map.board.n_adc
            for i, code in enumerate(codes[:n_adc]):
                self.ai[i] = int(code)
            for i, code in enumerate(codes[n_adc:]):
                self.counter[i] = int(code)
        self._callback = STEP(step)           # keep a reference: C holds only the pointer
        self.lib.stub_set_step_callback(self._callback)
