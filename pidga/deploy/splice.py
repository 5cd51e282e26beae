"""Edits spliced into the text of a user's YAML file, everything else kept byte for byte.

``pidga export --into`` changes the gains of one controller in a file the user owns. Dumping a
parsed document back rewrites what it did not mean to touch (``key :`` becomes ``key:``,
``.NAN`` becomes ``.nan``, whitespace-only lines vanish, flow lists are reflowed, a BOM is
dropped). Here the file is parsed only to find *where* things are (``ruamel.yaml``'s line and
column marks); the new text is the old text with single scalars replaced, whole lines of stale
keys removed, and new lines inserted, in the file's own indentation and line ending.

:class:`Splice` collects the edits and applies them; :func:`read_user_yaml` reads a file as a
user wrote it (a BOM, CRLF line ends) and its parsed tree.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pidga.exceptions import ConfigError

BOM = "\ufeff"
#: A scalar's text at the start of a string: quoted (escapes kept), or plain up to a comment.
_QUOTED = re.compile(r"""("(?:[^"\\]|\\.)*"|'(?:[^']|'')*')""")
_PLAIN_END = re.compile(r"\s+#|\s*$")


@dataclass
class UserYaml:
    """A YAML file as its user wrote it: ``lines`` with their line ends, the BOM, the newline
    the file uses, and ruamel's round-trip tree (for positions only)."""

    path: Path
    lines: list[str]
    bom: bool
    newline: str
    data: Any

    def text_of(self, lines: list[str]) -> str:
        """The file's text made of ``lines`` (its BOM kept)."""
        return (BOM if self.bom else "") + "".join(lines)


def read_user_yaml(path: Path, field_name: str = "--into") -> UserYaml:
    """Read ``path`` as text (UTF-8, with or without a BOM) and parse it; one-line errors for a
    file that is missing, binary, not UTF-8 or not YAML."""
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ConfigError(field_name, f"{path}: no such file") from None
    except IsADirectoryError:
        raise ConfigError(field_name, f"{path} is a folder, not a file") from None
    except PermissionError:
        raise ConfigError(field_name, f"{path}: permission denied (cannot read it)") from None
    if b"\0" in raw:
        raise ConfigError(field_name, f"{path} is a binary file, not a ros2_control YAML")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(field_name, f"{path} is not UTF-8 text (byte {exc.start})") from None
    bom = text.startswith(BOM)
    body = text[1:] if bom else text
    lines = body.splitlines(keepends=True)
    newline = "\r\n" if any(line.endswith("\r\n") for line in lines) else "\n"
    try:
        from ruamel.yaml import YAML
    except ImportError:  # pragma: no cover - a dependency
        raise ConfigError(field_name, "needs ruamel.yaml (pip install ruamel.yaml)") from None
    y = YAML()
    try:
        data = y.load(body)
    except Exception as exc:  # ruamel's parser errors have no common public base
        raise ConfigError(field_name, f"{path} is not YAML ({str(exc).splitlines()[0]})") from None
    return UserYaml(path, lines, bom, newline, data)


def scalar_end(line: str, col: int) -> int:
    """Where the scalar starting at ``col`` of ``line`` ends (a quoted one with its quotes; a
    plain one before a comment or the line end)."""
    quoted = _QUOTED.match(line, col)
    if quoted:
        return quoted.end()
    m = _PLAIN_END.search(line.rstrip("\r\n"), col)
    return m.start() if m else len(line.rstrip("\r\n"))


def flow_span(lines: list[str], line: int, col: int) -> tuple[int, int]:
    """``(line, col)`` just past the ``}`` closing the one-line flow mapping opened at
    ``(line, col)``; a flow mapping over several lines is refused."""
    text = lines[line]
    depth, quote = 0, ""
    for k in range(col, len(text)):
        ch = text[k]
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch == "{":
            depth += 1
        elif ch == "}":
            depth -= 1
            if depth == 0:
                return line, k + 1
    raise ValueError("a flow mapping over several lines")


def split_flow(body: str) -> list[str]:
    """The items of a flow mapping's inside ``body`` (between the braces), split at its
    top-level commas, each with its own spacing."""
    items, depth, quote, start = [], 0, "", 0
    for k, ch in enumerate(body):
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            items.append(body[start:k])
            start = k + 1
    items.append(body[start:])
    return [item for item in items if item.strip()]


@dataclass
class Splice:
    """Edits to a file's lines, applied together (positions refer to the original lines).

    ``replace`` a span of one line, ``delete`` whole lines, ``insert`` new lines before a line
    (``len(lines)`` inserts at the end)."""

    lines: list[str]
    newline: str
    replaced: dict[int, list[tuple[int, int, str]]] = field(default_factory=dict)
    deleted: set[int] = field(default_factory=set)
    inserted: dict[int, list[str]] = field(default_factory=dict)

    def replace(self, line: int, start: int, end: int, text: str) -> None:
        self.replaced.setdefault(line, []).append((start, end, text))

    def delete(self, line: int) -> None:
        self.deleted.add(line)

    def insert(self, before: int, new_lines: list[str]) -> None:
        self.inserted.setdefault(before, []).extend(new_lines)

    def apply(self) -> list[str]:
        out: list[str] = []
        lines = list(self.lines)
        if lines and not lines[-1].endswith(("\n", "\r")) and self.inserted.get(len(lines)):
            lines[-1] += self.newline  # a last line without its end gets one before new lines follow
        for k, line in enumerate(lines + [""]):
            out += [text + self.newline for text in self.inserted.get(k, [])]
            if k == len(lines) or k in self.deleted:
                continue
            for start, end, text in sorted(self.replaced.get(k, []), reverse=True):
                line = line[:start] + text + line[end:]
            out.append(line)
        return out


def block_end(lines: list[str], first: int, indent: int) -> int:
    """The line after the block that starts at line ``first`` and holds every following line
    indented deeper than ``indent`` (blank and comment lines inside it included, trailing
    blank lines left out)."""
    last = first
    for k in range(first + 1, len(lines)):
        stripped = lines[k].strip()
        if not stripped:
            continue
        if len(lines[k]) - len(lines[k].lstrip(" ")) <= indent:
            break
        last = k
    return last + 1


def user_file_target(path: str | Path, field_name: str = "--into") -> tuple[Path, os.stat_result]:
    """The file a user's ``path`` names (through symbolic links) and its status, if pidga may
    replace it as an edit; a read-only file, or one in a folder pidga cannot write, is refused in
    one line (call it before any work, so that a refusal comes first)."""
    link = Path(path)
    real = Path(os.path.realpath(link))
    try:
        st = real.stat()
    except OSError as exc:
        raise ConfigError(field_name, f"{link}: {exc.strerror or exc}") from None
    mode = st.st_mode & 0o7777
    if not os.access(real, os.W_OK) or not (mode & 0o222):
        raise ConfigError(field_name, f"{link} is read-only (mode {mode:04o}): pidga leaves it as it is; make it "
                          "writable, or write the result elsewhere with --out")  # fmt: skip
    if not os.access(real.parent, os.W_OK | os.X_OK):
        raise ConfigError(field_name, f"{link}: its folder {real.parent} is not writable, so the file cannot be "
                          "replaced whole; write the result elsewhere with --out")  # fmt: skip
    return real, st


def write_user_file(path: str | Path, text: str, field_name: str = "--into") -> Path:
    """Write ``text`` over the user's file at ``path`` as an edit of it: through a symbolic link
    to the file it names (the link stays a link), with the file's mode (and owner, where
    allowed) kept, atomically (:func:`user_file_target` refuses what it may not replace).
    Returns the file written."""
    from pidga.outputs.results import atomic_write_text

    real, st = user_file_target(path, field_name)
    atomic_write_text(real, text)
    os.chmod(real, st.st_mode & 0o7777)
    try:
        os.chown(real, st.st_uid, st.st_gid)
    except OSError:  # not ours to give away: the owner stays whoever wrote it
        pass
    return real
