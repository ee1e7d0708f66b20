"""What the text of a scenario or study file may hold (names, descriptions, layer names), and the file names made
from a name.

This text reaches file names, the offline HTML, the viser panel, CZML (shown as HTML by Cesium), figure titles, the
recordings' metadata and the terminal. It is checked here once, when a file is read; every output escapes it for
its own syntax as well (HTML, JSON in a page, mathtext, the terminal), so what passes these rules shows as text.

>>> text_problem("paper_20km_1mm")
''
>>> text_problem("a\\x1b[2Jb")
'holds a control character (U+001B) at character 2'
>>> file_stem("../../x"), file_stem("/abs/path"), file_stem("..")
('_._.._x', '_abs_path', '_.')
"""

import unicodedata

MAX_NAME_CHARS = 200
"""Most characters of a name (one line): a label that figure titles, the viewer's header, the progress line and
file names show whole; the longest shipped name has 33."""
MAX_TEXT_CHARS = 10_000
"""Most characters of a description: a few paragraphs, carried whole into the recordings, CZML and the viewer; the
longest shipped description has 313."""
MAX_STEM_BYTES = 200
"""Most UTF-8 bytes of a file name's stem made from a name: file names hold at most 255 bytes on ext4, XFS and
APFS (255 UTF-16 units on NTFS), and this leaves room for what is put after the stem (``_trial12345.toml``,
``.mcap``)."""

BIDI_CONTROLS = frozenset("\u202a\u202b\u202c\u202d\u202e\u2066\u2067\u2068\u2069")
"""Unicode's explicit bidirectional embeddings, overrides and isolates (UAX #9): they reorder how the text after
them shows, so a name could read as something it is not (CVE-2021-42574, "Trojan Source")."""

_REFUSED = {"Cc": "a control character", "Cs": "a lone surrogate", "Zl": "a line separator", "Zp": "a line separator"}
"""Unicode general categories a name or description may not hold: C0 and C1 controls, DEL (terminal escape
sequences, NUL), unpaired surrogates (no UTF-8 file can hold them) and the line and paragraph separators."""


def text_problem(value, multiline: bool = False, limit: int = MAX_NAME_CHARS) -> str:
    """Why ``value`` is not allowed as one line of text (a name) or, with ``multiline``, as a description, which
    may also hold newlines and tabs; "" if it is allowed."""
    if not isinstance(value, str):
        return f"must be a string, got {type(value).__name__}"
    if len(value) > limit:
        return f"is {len(value):,} characters long; the limit is {limit:,}"
    for i, ch in enumerate(value):
        if multiline and ch in "\n\t":
            continue
        what = "a bidirectional control" if ch in BIDI_CONTROLS else _REFUSED.get(unicodedata.category(ch))
        if what:
            return f"holds {what} (U+{ord(ch):04X}) at character {i + 1}"
    return ""


def label_problem(name, description, name_limit: int = MAX_NAME_CHARS) -> tuple[str, str] | None:
    """(key, why) for the first of a file's ``name`` and ``description`` that is not allowed, or None."""
    for key, value, multiline, limit in (
        ("name", name, False, name_limit),
        ("description", description, True, MAX_TEXT_CHARS),
    ):
        problem = text_problem(value, multiline, limit)
        if problem:
            return key, problem
    return None


def file_stem(name: str, fallback: str = "run") -> str:
    """A file name's stem made from ``name`` that stays inside the folder it is put in: letters, digits, "-", "_"
    and "." kept, anything else (path separators too) made "_", a leading "." made "_" (no "..", no hidden file),
    cut to ``MAX_STEM_BYTES`` bytes of UTF-8; ``fallback`` if nothing is left."""
    stem = "".join(c if c.isalnum() or c in "-_." else "_" for c in name)
    if stem.startswith("."):
        stem = "_" + stem[1:]
    return stem.encode("utf-8")[:MAX_STEM_BYTES].decode("utf-8", errors="ignore") or fallback
