"""Build and drive the comedilib stand-in (src/daq_bridge/daq_bridge/stub/comedi_stub.c)."""
import ctypes
import shutil
import subprocess
from pathlib import Path

import numpy as np

SOURCE = Path(__file__).resolve().parents[1] / "src" / "daq_bridge" / "daq_bridge" / "stub" / "comedi_stub.c"
COMPILER = shutil.which("cc") or shutil.which("gcc")
STEP = ctypes.CFUNCTYPE(None)


def build(directory: Path) -> Path:
    """Compile the stub into a shared library in ``directory``."""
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
        def step():
            board.write(np.array(self.ao[:], dtype=np.int64))
            board.step()
            codes = board.read()
            n_adc = board.channel_map.board.n_adc
            for i, code in enumerate(codes[:n_adc]):
                self.ai[i] = int(code)
            for i, code in enumerate(codes[n_adc:]):
                self.counter[i] = int(code)
        self._callback = STEP(step)           # keep a reference: C holds only the pointer
        self.lib.stub_set_step_callback(self._callback)
