"""What reading a recording may raise when the file is cut or corrupt: every reader of MCAP
files catches these, and says so in one line or reads what came before."""

from __future__ import annotations

import struct

import zstandard
from mcap.exceptions import McapError

#: a cut file, a corrupt record, a chunk that does not decompress (zstd; lz4 raises RuntimeError)
BROKEN: tuple[type[BaseException], ...] = (
    McapError,
    OSError,
    ValueError,
    EOFError,
    struct.error,
    zstandard.ZstdError,
    RuntimeError,
    KeyError,
    IndexError,
    OverflowError,  # a length field flipped: past any index
    MemoryError,  # … or past any memory
)
