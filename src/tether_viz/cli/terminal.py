"""What the command line writes to the terminal, made inert: file names, keys and values it echoes could hold
escape sequences (``ESC ] 0 ; title BEL`` retitles the window, ``ESC [ 2 J`` clears the screen) or bidirectional
overrides, so every such character is written as its Python escape instead.

>>> inert("a\\x1b]0;pwned\\x07b\\x00\\u202e")
'a\\\\x1b]0;pwned\\\\x07b\\\\x00\\\\u202e'
"""

import sys
from contextlib import contextmanager

KEPT = "\n\r\t"
"""The control characters written as they are: line ends, and the carriage return the progress bars redraw with
(it moves the cursor to the start of the line and changes nothing else)."""

_ESCAPES = {
    code: f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}"
    for code in [*range(0x20), *range(0x7F, 0xA0), *range(0x202A, 0x202F), *range(0x2066, 0x206A), 0x2028, 0x2029]
    if chr(code) not in KEPT
}
"""C0 and C1 controls and DEL, the bidirectional embeddings, overrides and isolates, the line and paragraph
separators: each to its escape, for ``str.translate``."""


def inert(text: str) -> str:
    """``text`` with every control character but ``KEPT`` written as its escape (ESC as ``\\x1b``)."""
    return text.translate(_ESCAPES)


class InertStream:
    """A text stream writing ``inert`` text to the stream it wraps (everything else passes through)."""

    def __init__(self, stream):
        self._stream = stream

    def write(self, text: str) -> int:
        self._stream.write(inert(text))
        return len(text)

    def __getattr__(self, name):
        return getattr(self._stream, name)


@contextmanager
def inert_output():
    """Within the block, ``sys.stdout`` and ``sys.stderr`` write inert text."""
    out, err = sys.stdout, sys.stderr
    sys.stdout, sys.stderr = InertStream(out), InertStream(err)
    try:
        yield
    finally:
        sys.stdout, sys.stderr = out, err
